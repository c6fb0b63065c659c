"""The command line starts fast: ``shellfriction --help`` loads numpy, scipy.sparse and the case's
table and nothing heavier (no scipy.linalg, no solver, no model, no plotting or file library),
and its import time stays within 1.5 times that of ``import numpy, scipy.sparse`` (measured as
a ratio in the same test, the best of three fresh interpreters each, so that a loaded machine
slows both sides alike)."""

import os
import subprocess
import sys


#: modules the --help path must not load (each costs more than the start-up budget allows)
HEAVY = ("scipy.linalg", "scipy.sparse.linalg", "scipy.spatial", "scipy.interpolate",
         "matplotlib", "xarray", "pandas", "h5py", "h5netcdf", "pyamg", "threadpoolctl",
         "shellfriction.models.model_a", "shellfriction.models.model_b.solver",
         "shellfriction.geometry.chart", "shellfriction.fem.elasticity",
         "shellfriction.studies.sweep", "shellfriction.plotting.figures")

PROBE = """
import sys, contextlib, io
with contextlib.redirect_stdout(io.StringIO()):
    try:
        from shellfriction.cli.commands import main
        main(["--help"])
    except SystemExit:
        pass
print("\\n".join(sorted(sys.modules)))
"""


def _env():
    return dict(os.environ, OMP_NUM_THREADS="1", OPENBLAS_NUM_THREADS="1")


def test_help_loads_nothing_heavy():
    p = subprocess.run([sys.executable, "-c", PROBE], capture_output=True, text=True,
                       env=_env(), timeout=120)
    assert p.returncode == 0, p.stderr
    loaded = set(p.stdout.split())
    assert "shellfriction.config.case" in loaded           # the keys table is real
    assert not [m for m in HEAVY if m in loaded]


def _import_seconds(code: str) -> float:
    """The cumulative import time (-X importtime, s) of all top-level imports of ``code``."""
    p = subprocess.run([sys.executable, "-X", "importtime", "-c", code], capture_output=True,
                       text=True, env=_env(), timeout=120)
    assert p.returncode == 0, p.stderr
    total = 0
    for line in p.stderr.splitlines():
        if line.startswith("import time:") and "|" in line:
            _, cum, name = line.split("|")
            if cum.strip().isdigit() and name.startswith(" ") and not name.startswith("  "):
                total += int(cum)
    return total * 1e-6


def test_help_imports_within_one_and_a_half_times_numpy_and_scipy_sparse():
    base = min(_import_seconds("import numpy, scipy.sparse") for _ in range(3))
    help_ = min(_import_seconds(PROBE) for _ in range(3))
    assert base > 0
    assert help_ <= 1.5 * base, f"--help imports {help_:.3f} s against {base:.3f} s"
