"""The package's import layering, checked statically with :mod:`ast`.

Every ``import`` / ``from ... import`` in every module of the package is collected -- at module
level, inside functions, methods and ``if`` blocks alike (``if TYPE_CHECKING:`` imports count too),
relative or absolute, plus ``importlib.import_module("shellfriction....")`` calls with a literal
argument -- and each import of another package module must be permitted by :data:`ALLOWED`.

Layers, lowest first::

    errors -> expr -> geometry (geometry, surfaces, chart) -> grid (mesh)
      -> materials (elasticity, shell, friction) -> solvers/*
      -> models (shell_model, two_body) -> compare -> data (config, results, io)
      -> apps (sweep, plot, paper) -> api -> package (__init__: the facade) -> cli

A module may import its own layer and the layers below it, with the narrowings and the one
exception written out in :data:`ALLOWED` (solvers use only errors and each other; verification
uses only geometry; results, a plain data module, may be imported by the models and compare).
A module that the table does not classify is reported too: a new module needs a layer.
"""

from __future__ import annotations

import ast
import textwrap
from pathlib import Path

import pytest

import shellfriction

PKG = "shellfriction"
PKG_DIR = Path(shellfriction.__file__).resolve().parent

# ================================================================================ the rules
#: layer of every group, lowest first
LAYERS = ("errors", "expr", "geometry", "grid", "materials", "solvers", "models", "compare", "data",
          "apps", "api", "package", "cli")
LAYER_OF_GROUP = {
    "errors": "errors", "expr": "expr", "geometry": "geometry", "grid": "grid",
    "materials": "materials",
    "solvers": "solvers", "models": "models", "compare": "compare",
    "config": "data", "results": "data", "io": "data",
    "apps": "apps", "api": "api", "package": "package", "cli": "cli",
    "verification": "geometry",          # an independent cross-check built on geometry only
}

#: module (dotted, relative to the package) -> group; the subpackages solvers.* and
#: verification.* are grouped by their first component, the package root "" is "package"
GROUP_OF_MODULE = {
    "errors": "errors",
    "expr": "expr",
    "geometry": "geometry", "surfaces": "geometry", "chart": "geometry",
    "mesh": "grid",
    "elasticity": "materials", "mixed": "materials", "locking": "materials",
    "shell": "materials", "friction": "materials",
    "shell_model": "models", "two_body": "models", "resources": "models",
    "two_body_sparse": "models", "interface": "models", "scaling": "models",
    "tresca": "models",
    "loads": "models",
    "compare": "compare",
    "config": "config", "results": "results", "io": "io",
    "provenance": "results", "atomic": "io", "json_io": "io", "netcdf_io": "io", "vtk_io": "io",
    "cf_metadata": "io",
    "sweep": "apps", "plot": "apps", "paper": "apps",
    "dirlock": "apps", "workers": "apps", "sweep_plan": "apps", "interrupts": "apps",
    "contactplot": "apps", "plot3d": "apps", "deformedplot": "apps", "sweepplot": "apps",
    "loadsplot": "apps", "thickness_study": "apps",
    "api": "api",
    "cli": "cli", "cliparse": "cli",
    "clitext": "cli",
}
SUBPACKAGE_GROUPS = ("solvers", "verification")


def _up_to(layer: str) -> frozenset:
    """Every group whose layer is ``layer`` or lower."""
    top = LAYERS.index(layer)
    return frozenset(g for g, lay in LAYER_OF_GROUP.items()
                     if LAYERS.index(lay) <= top and g != "verification")


#: importer group -> the groups it may import (its own group included where allowed)
ALLOWED: dict[str, frozenset] = {
    "errors":       frozenset(),
    "expr":         frozenset({"errors"}),                      # the safe formula parser
    "geometry":     frozenset({"errors", "expr", "geometry"}),
    "grid":         frozenset({"errors", "geometry", "grid"}),
    "materials":    frozenset({"errors", "geometry", "grid", "materials"}),
    "solvers":      frozenset({"errors", "solvers"}),           # pure linear algebra
    "models":       frozenset({"errors", "expr", "geometry", "grid", "materials", "solvers",
                               "models", "results"}),                     # results: plain data (exception)
    "compare":      _up_to("compare") | {"results"},            # results: plain data (exception)
    "results":      frozenset({"errors"}),                      # imported by models: stays low
    "config":       _up_to("data"),
    "io":           _up_to("data"),
    "apps":         _up_to("apps"),
    "api":          _up_to("api"),
    "package":      _up_to("package"),
    "cli":          _up_to("cli"),
    "verification": frozenset({"geometry"}),
}
#: the only imports of a higher layer that ALLOWED grants
UPWARD_EXCEPTIONS = {("models", "results"), ("compare", "results")}


def group_of(rel: str) -> str | None:
    """The group of a module given relative to the package ("" = the package root)."""
    if rel == "":
        return "package"
    head = rel.split(".")[0]
    if head in SUBPACKAGE_GROUPS:
        return head
    return GROUP_OF_MODULE.get(rel)


def is_allowed(importer: str, imported: str) -> bool:
    """May module ``importer`` import module ``imported`` (both relative to the package)?"""
    gi, gt = group_of(importer), group_of(imported)
    return gi is not None and gt is not None and gt in ALLOWED[gi]


# ============================================================================== the checker
def package_modules(pkg_dir: Path, pkg: str = PKG) -> dict[str, Path]:
    """Absolute dotted name -> file of every module of the package at ``pkg_dir``."""
    out = {}
    for path in sorted(pkg_dir.rglob("*.py")):
        if "__pycache__" in path.parts:
            continue
        parts = list(path.relative_to(pkg_dir).with_suffix("").parts)
        if parts[-1] == "__init__":
            parts = parts[:-1]
        out[".".join([pkg, *parts])] = path
    return out


def _literal_import_module(node: ast.Call) -> str | None:
    f = node.func
    name = f.attr if isinstance(f, ast.Attribute) else f.id if isinstance(f, ast.Name) else None
    if name in ("import_module", "__import__") and node.args \
            and isinstance(node.args[0], ast.Constant) and isinstance(node.args[0].value, str):
        return node.args[0].value
    return None


def imports_of(path: Path, modname: str, is_package: bool, known: set[str]) -> list[tuple]:
    """``(lineno, absolute module name)`` of every import in the file, at any depth.

    ``from X import name`` counts as an import of ``X.name`` when that is a module of the
    package (``from . import shell_model``), else of ``X`` (``from .config import Case``)."""
    tree = ast.parse(path.read_text(encoding="utf-8"), filename=str(path))
    package = modname.split(".") if is_package else modname.split(".")[:-1]
    out = []
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            out += [(node.lineno, a.name) for a in node.names]
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                if node.level > len(package):
                    raise AssertionError(f"{path}:{node.lineno}: relative import beyond the "
                                         "top-level package")
                base = package[:len(package) - node.level + 1]
                mod = ".".join(base + ([node.module] if node.module else []))
            else:
                mod = node.module
            for a in node.names:
                cand = f"{mod}.{a.name}"
                out.append((node.lineno, cand if cand in known else mod))
        elif isinstance(node, ast.Call) and (target := _literal_import_module(node)):
            out.append((node.lineno, target))
    return out


def _rel(absname: str, pkg: str) -> str | None:
    if absname == pkg:
        return ""
    if absname.startswith(pkg + "."):
        return absname[len(pkg) + 1:]
    return None                       # not our package (numpy, scipy, ...)


def import_edges(pkg_dir: Path, pkg: str = PKG) -> list[tuple[str, str, str]]:
    """``(importer, imported, "file:line")`` for every import of a package module, both names
    relative to the package."""
    mods = package_modules(pkg_dir, pkg)
    edges = []
    for name, path in mods.items():
        for lineno, target in imports_of(path, name, path.name == "__init__.py", set(mods)):
            rel = _rel(target, pkg)
            if rel is not None:
                edges.append((_rel(name, pkg), rel, f"{path}:{lineno}"))
    return edges


def find_violations(pkg_dir: Path, pkg: str = PKG) -> list[str]:
    """One readable line per forbidden or unclassifiable import."""
    out = []
    for name in package_modules(pkg_dir, pkg):
        rel = _rel(name, pkg)
        if group_of(rel) is None:
            out.append(f"{name}: module not in the layer table (add it to GROUP_OF_MODULE)")
    for importer, imported, where in import_edges(pkg_dir, pkg):
        if importer == imported or group_of(importer) is None:
            continue
        gt = group_of(imported)
        if gt is None:
            out.append(f"{where}: {importer or pkg} imports {imported}, which is not in the "
                       "layer table")
        elif not is_allowed(importer, imported):
            gi = group_of(importer)
            out.append(f"{where}: {importer or pkg} ({gi}) imports {imported} ({gt}); {gi} may "
                       f"import only: {', '.join(sorted(ALLOWED[gi])) or 'nothing'}")
    return out


# =================================================================================== tests
def test_package_layering():
    violations = find_violations(PKG_DIR)
    assert not violations, "layering violations:\n" + "\n".join(violations)


def test_checker_sees_the_real_imports():
    """Sanity: module-level, function-level, relative (one and two dots) imports are found."""
    edges = {(a, b) for a, b, _ in import_edges(PKG_DIR)}
    assert ("cli", "errors") in edges                   # module level, relative
    assert ("api", "shell_model") in edges              # function level, `from . import x`
    assert ("shell_model", "solvers.cone") in edges
    assert ("solvers.cone", "errors") in edges          # `from ..errors import ...`
    assert ("verification.cartesian_fem", "geometry") in edges   # absolute
    assert ("package", "api") not in edges and ("", "api") in edges


def test_rule_table_is_layered():
    """ALLOWED never grants an import of a higher layer except the listed exceptions, nothing
    but cli may import cli, and every group has a rule."""
    assert set(ALLOWED) == set(LAYER_OF_GROUP)
    assert set(GROUP_OF_MODULE.values()) | set(SUBPACKAGE_GROUPS) | {"package"} == set(ALLOWED)
    for importer, allowed in ALLOWED.items():
        for imported in allowed:
            up = LAYERS.index(LAYER_OF_GROUP[imported]) > LAYERS.index(LAYER_OF_GROUP[importer])
            assert not up or (importer, imported) in UPWARD_EXCEPTIONS, (importer, imported)
    assert [g for g, allowed in ALLOWED.items() if "cli" in allowed] == ["cli"]


# the brief's concrete rules, on module names (relative to the package)
_HIGH = ("shell_model", "two_body", "compare", "sweep", "io", "plot", "cli", "api", "paper",
         "config", "")
_FORBIDDEN = (
    [(low, high) for low in ("errors", "geometry", "surfaces", "chart", "mesh") for high in
     ("mesh", "elasticity", "shell", "friction", "solvers.linear", "results", *_HIGH)
     if LAYERS.index(LAYER_OF_GROUP[group_of(low)])
     < LAYERS.index(LAYER_OF_GROUP[group_of(high)])]
    + [("errors", "geometry"), ("geometry", "mesh"), ("chart", "mesh")]
    + [(m, high) for m in ("elasticity", "shell", "friction") for high in _HIGH]
    + [("solvers.linear", m) for m in ("geometry", "mesh", "elasticity", "shell", "friction",
                                       "shell_model", "results", "config", "")]
    + [(m, high) for m in ("shell_model", "two_body") for high in
       ("compare", "sweep", "io", "plot", "cli", "api", "paper")]
    + [(m, "cli") for m in GROUP_OF_MODULE if GROUP_OF_MODULE[m] != "cli"]
    + [("verification.cartesian_fem", m) for m in ("errors", "mesh", "elasticity",
                                                   "solvers.linear", "shell_model", "config")]
)
_PERMITTED = [("solvers.cone", "solvers.lcp"), ("solvers.cone", "errors"),
              ("shell_model", "results"), ("two_body", "results"), ("compare", "results"),
              ("shell_model", "solvers.newton"), ("verification.cartesian_fem", "geometry"),
              ("io", "results"), ("sweep", "config"), ("api", "sweep"), ("cli", "api"),
              ("cli", ""), ("", "api"), ("mesh", "geometry"), ("elasticity", "mesh"),
              ("chart", "surfaces"), ("surfaces", "expr"), ("verification.cartesian_fem",
                                                           "chart")]


@pytest.mark.parametrize("importer, imported", _FORBIDDEN)
def test_rules_forbid(importer, imported):
    assert not is_allowed(importer, imported)


@pytest.mark.parametrize("importer, imported", _PERMITTED)
def test_rules_permit(importer, imported):
    assert is_allowed(importer, imported)


# ================================================================== self-test of the checker
_SYNTHETIC = {
    "__init__.py": "from .api import solve\n",
    "errors.py": "from . import __version__\n",                        # the package root
    "geometry.py": "import math\n\ndef f():\n    from .cli import main\n    return main\n",
    "mesh.py": "import numpy as np\nimport shellfriction.sweep\n",
    "elasticity.py": "from shellfriction import config\nfrom .mesh import Grid\n",
    "results.py": "import numpy\n",
    "shell_model.py": ("from .results import Result\nfrom .solvers.qp import solve\n"
                       "class M:\n    def run(self):\n        if True:\n"
                       "            from . import io\n"),
    "two_body.py": "import importlib\nio = importlib.import_module('shellfriction.plot')\n",
    "solvers/__init__.py": "",
    "solvers/qp.py": ("from ..geometry import Ellipse\nfrom . import linear\n"
                      "from ..errors import E\n"),
    "solvers/linear.py": "from .. import errors\n",
    "verification/__init__.py": "",
    "verification/fem.py": ("from shellfriction.geometry import Ellipse\n"
                            "from shellfriction.mesh import Grid\n"),
    "api.py": "from .config import Case\n\ndef solve():\n    from .cli import main\n",
    "cli.py": "from . import api\nfrom .sweep import sweep\n",
    "config.py": "", "io.py": "", "plot.py": "", "sweep.py": "",
    "newmod.py": "from .errors import E\n",                              # unclassified
}
_EXPECTED = {                          # (importer, imported) of every violation planted above
    ("errors", ""), ("geometry", "cli"), ("mesh", "sweep"), ("elasticity", "config"),
    ("shell_model", "io"), ("two_body", "plot"), ("solvers.qp", "geometry"),
    ("verification.fem", "mesh"), ("api", "cli"),
}


def _write_package(root: Path, files: dict) -> Path:
    pkg = root / PKG
    for name, text in files.items():
        path = pkg / name
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(textwrap.dedent(text))
    return pkg


def test_checker_catches_synthetic_violations(tmp_path):
    pkg = _write_package(tmp_path, _SYNTHETIC)
    found = find_violations(pkg)
    flagged = {(a, b) for a, b, _ in import_edges(pkg) if not is_allowed(a, b)
               and group_of(a) is not None}
    assert flagged == _EXPECTED
    assert len(found) == len(_EXPECTED) + 1, "\n".join(found)
    assert any(line.startswith("shellfriction.newmod: module not in the layer table")
               for line in found)
    assert any("geometry.py:4: geometry (geometry) imports cli (cli)" in line for line in found)
    # the permitted imports of the same files are not reported
    assert not any(" imports results " in line or " imports solvers.linear " in line
                   for line in found)


def test_checker_passes_a_clean_package(tmp_path):
    clean = {k: v for k, v in _SYNTHETIC.items() if k != "newmod.py"}
    clean.update({"errors.py": "", "geometry.py": "from .errors import E\n",
                  "mesh.py": "from . import geometry\n", "elasticity.py": "from .mesh import G\n",
                  "shell_model.py": "from .results import R\nfrom .solvers import qp\n",
                  "two_body.py": "", "solvers/qp.py": "from . import linear\n",
                  "verification/fem.py": "from shellfriction.geometry import Ellipse\n",
                  "api.py": "from .config import Case\n"})
    assert find_violations(_write_package(tmp_path, clean)) == []


def test_checker_refuses_a_relative_import_beyond_the_package(tmp_path):
    pkg = _write_package(tmp_path, {"__init__.py": "", "errors.py": "from ... import x\n"})
    with pytest.raises(AssertionError, match="beyond the top-level package"):
        find_violations(pkg)
