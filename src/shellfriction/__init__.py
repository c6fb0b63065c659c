"""shellfriction — frictional contact of a thin body with a curvilinear elastic foundation.

Model A: a Koiter shell on the foundation under the displacement-based friction condition
(Hypothesis 1), solved exactly as the convex minimisation of Theorem 1. Model B: the overlying
body as a full elastic body with the regularised two-body Coulomb law (modified Kikuchi–Oden),
solved by Newton's method. See the README for a tutorial.
"""

# The submodules shellfriction.compare and shellfriction.sweep are loaded first, so that the
# package attributes of the same names end up bound to the API functions (and stay bound: a
# later `import shellfriction.sweep` finds the module in sys.modules and leaves them alone).
from . import compare as _compare_module  # noqa: F401
from . import sweep as _sweep_module  # noqa: F401
from .api import MODELS, Case, build_case, compare, solve, sweep
from .errors import (ConvergenceError, GeometryError, ParameterError, ShellFrictionError,
                     SolverError)

__version__ = "0.1.0"

__all__ = ["Case", "build_case", "solve", "compare", "sweep", "MODELS", "ShellFrictionError",
           "ParameterError", "GeometryError", "SolverError", "ConvergenceError", "__version__"]
