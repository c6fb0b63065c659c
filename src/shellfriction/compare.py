"""The comparison of Model A (shell) against Model B (two-body Coulomb): the paper's relative error
between the foundation fields (section 3.2), on a common grid.

    RelativeError(u^i) = sqrt(Σ_kl |u^i_A - u^i_B|²) / sqrt(Σ_kl |u^i_A|² + |u^i_B|²)

with the sums over the nodes (y²_k, y³_l) of a uniform grid of the foundation (the paper: N × N
with N = 250). When both models were solved on the same grid the sums run over its nodes; when
they were not, both fields are interpolated (bilinearly in (x², x³), which is exact for the Q1
fields of :mod:`foundation`) onto the common grid given by ``grid=(N2, N3)``, by default the finer
of the two in each direction. The max-norm variant is max|u_A - u_B| / max(max|u_A|, max|u_B|).
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np

from .results import Result


def _on_grid(res: Result, x2, x3) -> np.ndarray:
    """Foundation field of a result on the tensor grid (x2, x3), shape (2, len(x2), len(x3))."""
    if len(x2) == res.N2 and len(x3) == res.N3 and np.allclose(x2, res.x2) and np.allclose(x3, res.x3):
        return res.u
    from scipy.interpolate import RegularGridInterpolator

    X2, X3 = np.meshgrid(x2, x3, indexing="ij")
    pts = np.column_stack([X2.ravel(), X3.ravel()])
    out = np.empty((2, len(x2), len(x3)))
    for c in range(2):
        f = RegularGridInterpolator((res.x2, res.x3), res.u[c], method="linear")
        out[c] = f(pts).reshape(X2.shape)
    return out


def relative_error(a: Result, b: Result, grid: tuple[int, int] | None = None) -> dict:
    """The paper's relative error and the max-norm variant for u² and u³ (dimensionless).

    Returns ``{"u2": .., "u3": .., "max_u2": .., "max_u3": .., "grid": [N2, N3]}``."""
    if grid is None:
        grid = (max(a.N2, b.N2), max(a.N3, b.N3))
    x3min = min(a.x3[0], b.x3[0])
    x2 = np.linspace(a.x2[0], a.x2[-1], grid[0])
    x3 = np.linspace(x3min, 0.0, grid[1])
    ua, ub = _on_grid(a, x2, x3), _on_grid(b, x2, x3)
    out = {}
    for c, name in enumerate(("u2", "u3")):
        d = ua[c] - ub[c]
        den = np.sqrt(np.sum(ua[c] ** 2 + ub[c] ** 2))
        out[name] = float(np.sqrt(np.sum(d**2)) / den) if den > 0 else 0.0
        mden = max(np.abs(ua[c]).max(), np.abs(ub[c]).max())
        out["max_" + name] = float(np.abs(d).max() / mden) if mden > 0 else 0.0
    out["grid"] = [int(grid[0]), int(grid[1])]
    return out


@dataclass
class Comparison:
    """Both models' results for one case and the relative errors between them."""

    shell: Result
    two_body: Result
    errors: dict
    seconds: float

    @property
    def relative_error(self) -> dict:
        return {"u2": self.errors["u2"], "u3": self.errors["u3"]}

    def summary(self, contact: bool = True) -> dict:
        """The JSON object of ``shellfriction compare --json``."""
        sa, sb = self.shell.summary(), self.two_body.summary()
        if not contact:
            sa.pop("contact")
            sb.pop("contact")
        return {
            "relative_error": self.relative_error,
            "max_norm_error": {"u2": self.errors["max_u2"], "u3": self.errors["max_u3"]},
            "comparison_grid": {"N2": self.errors["grid"][0], "N3": self.errors["grid"][1]},
            "parameters": sa["parameters"],
            "shell": sa,
            "two_body": sb,
            "seconds": self.seconds,
        }


def compare(case, grid: tuple[int, int] | None = None) -> Comparison:
    """Solve both models for ``case`` and compare their foundation fields."""
    from . import shell_model, two_body

    t0 = time.perf_counter()
    a = shell_model.solve(case)
    b = two_body.solve(case)
    return Comparison(shell=a, two_body=b, errors=relative_error(a, b, grid),
                      seconds=time.perf_counter() - t0)


def compare_summary(case) -> dict:
    """A compact JSON-able comparison (no contact arrays), the sweep task ``"compare"``."""
    return compare(case).summary(contact=False)
