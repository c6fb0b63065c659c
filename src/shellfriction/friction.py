"""Friction laws at the contact curve.

* :class:`DisplacementCone` — the displacement-based friction condition of Hypothesis 1,
  ``2 ν_F g₃ u³ + (u_α u^α)^½ ≤ 0``, a second-order cone in (u¹, u², u³) at every point of ω.
  On the cylinder (u¹ = 0, g₃ = 1, (u_α u^α)^½ = φ|u²|) it is exactly the pair of linear
  inequalities ``2 ν_F u³ ± φ u² ≤ 0`` per contact node: :meth:`linear_constraints` returns them
  as a sparse matrix G with ``G w ≤ 0``.
* :func:`kikuchi_oden` — the regularised Coulomb law of Model B (paper, section 3) with its
  derivative: the traction magnitude factor ``s / max(|s|, ε)`` of a relative slip s.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp

from .errors import check_positive


@dataclass(frozen=True)
class DisplacementCone:
    """Hypothesis 1 on N contact nodes with metric factor ``phi = √(g₂₂)|_ω`` (length N).

    ``value(u2, u3[, u1])`` evaluates ``2 ν_F u³ + (u_α u^α)^½`` in the general (3D-surface)
    form; ``linear_constraints`` gives its exact polyhedral form for the cylinder.
    """

    nu_F: float
    phi: np.ndarray

    def __post_init__(self):
        check_positive("nu_F", self.nu_F)

    def value(self, u2, u3, u1=None, g11=1.0):
        """2 ν_F u³ + (g₁₁ (u¹)² + φ² (u²)²)^½ per node (orthogonal surface metric)."""
        t2 = (self.phi * np.asarray(u2)) ** 2
        if u1 is not None:
            t2 = t2 + g11 * np.asarray(u1) ** 2
        return 2.0 * self.nu_F * np.asarray(u3) + np.sqrt(t2)

    def linear_constraints(self) -> sp.csr_matrix:
        """G (2N × 2N) acting on ``w = [u², u³]`` of the contact nodes: row 2k is
        ``2ν_F u³_k + φ_k u²_k``, row 2k+1 is ``2ν_F u³_k - φ_k u²_k``; G w ≤ 0 ⇔ Hypothesis 1."""
        N = len(self.phi)
        k = np.arange(N)
        rows = np.concatenate([2 * k, 2 * k, 2 * k + 1, 2 * k + 1])
        cols = np.concatenate([k, N + k, k, N + k])
        vals = np.concatenate([self.phi, np.full(N, 2 * self.nu_F), -self.phi,
                               np.full(N, 2 * self.nu_F)])
        return sp.csr_matrix((vals, (rows, cols)), shape=(2 * N, 2 * N))


def kikuchi_oden(s, eps):
    """The regularised direction of the Kikuchi–Oden law and its derivative in s.

    ``g(s) = s/|s|`` if ``|s| ≥ ε`` (sliding branch), ``s/ε`` otherwise (linear branch). It is the
    derivative of the (ERRATA-corrected) functional ``K(|s| - ½ε)`` / ``½K s²/ε`` divided by K,
    continuous at |s| = ε. Returns ``(g, dg/ds, sliding)``.
    """
    s = np.asarray(s, float)
    sliding = np.abs(s) >= eps
    g = np.where(sliding, np.sign(s), s / eps)
    dg = np.where(sliding, 0.0, 1.0 / eps)
    return g, dg, sliding


def kikuchi_oden_potential(s, eps):
    """The functional density j_ε(s)/K: |s| - ½ε on the sliding branch, ½ s²/ε below it."""
    s = np.abs(np.asarray(s, float))
    return np.where(s >= eps, s - 0.5 * eps, 0.5 * s * s / eps)
