"""Result objects of both models (numpy only; files are written by :mod:`shellfriction.io`).

Array conventions: fields are ``(2, N2, N3)`` with the component (u², u³) first and the grid axes
(x², x³) last; u² is in rad (contravariant), u³ in m. Contact-row arrays have length N2.
Contact states: 0 = bonded (Model A: strict inequality in Hypothesis 1; Model B: stick, the
linear branch |slip| < ε), 1 = limiting equilibrium (Model A: equality; Model B: the sliding
branch).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

STATE_NAMES = ("bonded", "limiting")


@dataclass
class SolverInfo:
    status: str
    message: str = ""
    iterations: int = 0
    seconds: float = 0.0
    residual_history: list = field(default_factory=list)
    timings: dict = field(default_factory=dict)
    kkt: dict = field(default_factory=dict)
    method: str = ""
    n_factorisations: int = 0
    n_solves: int = 0

    def to_dict(self) -> dict:
        return dict(status=self.status, message=self.message, iterations=int(self.iterations),
                    seconds=float(self.seconds), residual_history=list(self.residual_history),
                    timings=dict(self.timings), kkt=dict(self.kkt), method=self.method,
                    n_factorisations=int(self.n_factorisations), n_solves=int(self.n_solves))


@dataclass
class Result:
    """One solve of Model A ("shell") or Model B ("two-body").

    Attributes
    ----------
    model : "shell" or "two-body"
    parameters : dict of the case (``Case.to_dict()``)
    x2 : (N2,) rad;  x3 : (N3,) m — the foundation grid
    u : (2, N2, N3) foundation displacement (u² rad, u³ m)
    X : (2, N2, N3) physical node positions (y, z) in m
    U_cart : (2, N2, N3) Cartesian displacement (U_y, U_z) in m
    contact : dict of (N2,) arrays on x³ = 0: x2, u2, u3, state (int8), gap (the friction
        function 2ν_F u³ + φ|u²| for Model A; the relative slip ψ₂(v² - u²) for Model B),
        traction (Model A: the friction-cone reaction per unit arc length, N/m²; Model B: the
        interface shear stress), pressure (Model B: -T³₃)
    u_bonded : (2, N2, N3) the bonded (unconstrained) Model A solution, or None
    body : for Model B, dict with x3 (N3b,), v (2, N2, N3b), X (2, N2, N3b), U_cart
    solver : SolverInfo
    extra : free-form diagnostics (JSON-able)
    provenance : where the result comes from (JSON-able; see :mod:`shellfriction.provenance`):
        empty unless the model recorded it; the files written by :mod:`shellfriction.io`
        always carry it (filled in at write time), and :func:`shellfriction.io.read_netcdf`
        restores it
    """

    model: str
    parameters: dict
    x2: np.ndarray
    x3: np.ndarray
    u: np.ndarray
    X: np.ndarray
    U_cart: np.ndarray
    contact: dict
    solver: SolverInfo
    u_bonded: np.ndarray | None = None
    body: dict | None = None
    extra: dict = field(default_factory=dict)
    provenance: dict = field(default_factory=dict)

    def __repr__(self) -> str:
        s = self.summary()
        return (f"<Result {self.model} on {self.N2}x{self.N3}: max|u2| = "
                f"{s['max_abs_u2']['value']:.4e} rad at x2 = {s['max_abs_u2']['x2']:.4f}, "
                f"min u3 = {s['min_u3']['value']:.4e} m, {int(np.sum(self.contact['state']))} "
                f"limiting nodes, solver {self.solver.status} in {self.solver.iterations} it>")

    @property
    def N2(self) -> int:
        return len(self.x2)

    @property
    def N3(self) -> int:
        return len(self.x3)

    def limiting_intervals(self) -> list[list[float]]:
        """Maximal runs of contact nodes at limiting equilibrium, as [x2_first, x2_last]."""
        return runs(self.contact["x2"], np.asarray(self.contact["state"]) == 1)

    def summary(self) -> dict:
        """The JSON summary of the command-line contract (``shellfriction solve --json``)."""
        c = self.contact
        u2, u3, x2 = np.asarray(c["u2"]), np.asarray(c["u3"]), np.asarray(c["x2"])
        i2 = int(np.argmax(np.abs(u2)))
        i3 = int(np.argmin(u3))
        return {
            "model": self.model,
            "parameters": dict(self.parameters),
            "grid": {"N2": self.N2, "N3": self.N3},
            "max_abs_u2": {"value": float(abs(u2[i2])), "x2": float(x2[i2])},
            "min_u3": {"value": float(u3[i3]), "x2": float(x2[i3])},
            "limiting_equilibrium": self.limiting_intervals(),
            "contact": {"x2": x2.tolist(), "u2": u2.tolist(), "u3": u3.tolist(),
                        "state": [STATE_NAMES[int(s)] for s in c["state"]]},
            "solver": {"status": self.solver.status, "iterations": int(self.solver.iterations),
                       "seconds": float(self.solver.seconds)},
        }


def runs(x, mask) -> list[list[float]]:
    """Maximal runs of True in ``mask`` as [[x_first, x_last], ...]."""
    mask = np.asarray(mask, bool)
    out = []
    i, n = 0, len(mask)
    while i < n:
        if mask[i]:
            j = i
            while j + 1 < n and mask[j + 1]:
                j += 1
            out.append([float(x[i]), float(x[j])])
            i = j + 1
        else:
            i += 1
    return out
