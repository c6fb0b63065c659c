"""Model B for given friction bounds (the Tresca problem), and the fixed point on the normal force
that solves Model B with the computed normal stress: the globalisation of
:func:`shellfriction.models.model_b.newton_path.solve_interface`.

Why. Model B with the computed normal stress is not a minimisation (the friction bound ν_F λ⁺
depends on the solution), and semismooth Newton on it has no merit function whose decrease means
progress. Where a thin body slides almost everywhere (a membrane on a circle near the capstan
bound), the rigid rotation about the centre is resisted only by the few stick nodes; a Newton
iterate that guesses them wrong has a singular Jacobian (in 2D a sliding node has no tangential
stiffness), and Newton, with or without backtracking or Levenberg–Marquardt damping, stalls.
For *fixed* bounds g_k ≥ 0 per interface node, however, the problem is convex:

    min_s  ½ sᵀ A s - bᵀ s + Σ_k g_k φ_ε(|s_k|),

s = R w the physical slips (R the Cholesky factor of the surface metric per node), A the
tangential interface stiffness (both bodies condensed onto the slips: the foundation's and the
body's face displacements eliminated exactly for given slips), b the condensed loads, and
φ₀(r) = r (exact Coulomb: Tresca friction) or φ_ε the Kikuchi–Oden (Huber) function
(r - ε/2 for r ≥ ε, r²/(2ε) below; ERRATA). Its minimiser exists and is unique whenever the
friction bounds can hold the loads, and it is found without any guess of the stick set: by the
interior-point method :func:`~shellfriction.solvers.cone.socqp.solve_socqp` on the second-order-cone
form (one cone (r_k, a_k), r_k ≥ |a_k|, per node with g_k > 0, cost g_k r_k; for ε > 0 the slip
is s_k = a_k + c_k with the quadratic cost g_k |c_k|²/(2ε), which is exactly Huber's function).

The fixed point on the bounds. Model B is the equation Φ(g) = g - ν_F λ⁺(s(g)) = 0 for the bounds
g per node, s(g) the Tresca solution and λ the normal force it implies (λ is affine in s).
Panagiotopoulos' iteration g ← ν_F λ⁺(s(g)) (Picard) converges for a thin membrane like the
exponential series of the capstan equation T' = ±ν_F T κ, but not in general: at ν_F ≈ 2 with a
stiff foundation it falls into a period-2 oscillation between a sliding and a sticking state.
So the bounds are updated by semismooth Newton on Φ: s(g) is piecewise affine, and on
the branch partition of the Tresca solution ds/dg follows from one linear solve, (A + D) ds =
-c dg on the nodes not in Coulomb stick (D, c the derivatives ∂t/∂s, ∂t/∂g of the friction force
t(s, g) of the law: on the sliding branch g (I - ŝŝᵀ)/|s| and ŝ; on the Kikuchi–Oden stick branch
g/ε I and s/ε), so J = I - ν_F H(λ) ∂λ/∂s ds/dg. Each step takes the Newton step in g (kept ≥ 0)
with backtracking on |Φ| (every trial one Tresca solve), or, where that fails, the best trial or
the Picard step. Once |Φ| is below 1 % of the bounds (or the stick set repeats), the semismooth
Newton method on the exact equations is started from the Tresca solution (its "polish": one step
once the branch partition is right, since the equations are piecewise linear in 2D); the answer
is that Newton solution, exact to the Newton tolerance, never the Tresca iterate itself (the
measured step counts are in docs/model_b_solver.md).

Rigid modes. On a circle the body's rotation about the centre has (to rounding) no elastic
stiffness: A is singular and, where the current bounds cannot hold the load, the Tresca problem
is unbounded. A tangential spring of stiffness δ = ``spring`` · max A_kk on every slip keeps it
bounded (it is not in the final equations: the polish has none); where the bounds do hold the load
it only shifts forces by about δ |s| (docs/model_b_solver.md). If the fixed point is reached and the polish still fails, δ is divided by 100 (down to
1e-14) and the iteration goes on. A fixed point without stick node is probed: with its friction
forces t = b - A s fixed, the slips of the linear problem with δ/100 are computed; if they grow
tenfold or more, the body is held by the spring alone and the rigid sliding mode diverges as
δ → 0: "friction cannot hold the body along its rigid sliding mode", no static equilibrium (on a
non-circular profile the elastic resistance to sliding holds the slips instead, and the
iteration goes on).
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np
import scipy.linalg as sla

from ...solvers.cone.socqp import solve_socqp

#: initial relative stiffness of the regularising tangential spring (see the module docstring)
SPRING = 1e-8
#: the smallest spring tried before giving up
SPRING_MIN = 1e-14


class SlipProblem:
    """The interface problem of an :class:`~shellfriction.models.model_b.interface.Interface`
    ``I`` reduced to the physical slips s = R w for given friction bounds (see the module docstring).

    With M = P_TT the slip stiffness of the interface (N/m per generalised slip; both bodies'
    face displacements eliminated for given slips), A = R⁻ᵀ M R⁻¹ + δ I (per physical slip, δ
    the spring). ``nodes`` are the interface nodes with tangential DOFs, ``blocks[j]`` the
    positions (in w and s) of node j's components."""

    def __init__(self, I, spring: float = SPRING):
        self.I = I
        self.Rinv = sla.solve_triangular(I.R, np.eye(I.nW)) if I.nW else np.zeros((0, 0))
        A0 = self.Rinv.T @ I.M @ self.Rinv
        self.A0 = 0.5 * (A0 + A0.T)
        self.a_max = float(np.abs(np.diag(self.A0)).max()) if I.nW else 1.0
        self.nodes = np.unique(I.node_T)
        self.blocks = [np.flatnonzero(I.node_T == k) for k in self.nodes]
        # λ = Λ s + λ₀: the normal force is affine in the slips
        self.Lam = I.Lw @ self.Rinv
        pos = np.full(I.n_nodes, -1)
        pos[I.node_N] = np.arange(I.node_N.size)
        self.row_N = pos[self.nodes]                # the λ entry of each node (-1: none)
        self.set_spring(spring)

    def set_spring(self, spring: float):
        """Set the regularising spring's relative stiffness (δ = spring · max A_kk)."""
        self.spring = float(spring)
        self.delta = self.spring * self.a_max
        self.A = self.A0 + self.delta * np.eye(self.A0.shape[0])

    def b(self) -> np.ndarray:
        """The condensed loads on the physical slips, R⁻ᵀ p_T."""
        return self.Rinv.T @ self.I.p[self.I.iT]

    def w(self, s) -> np.ndarray:
        """The slips w = R⁻¹ s of the physical slips s."""
        return self.Rinv @ s

    def node_lambda(self, lam) -> np.ndarray:
        """λ per node of ``nodes`` (0 where the node has no normal DOF)."""
        return np.where(self.row_N >= 0, lam[np.maximum(self.row_N, 0)], 0.0)

    def residual(self, g, s, eps: float = 0.0):
        """Φ(g) = g - ν_F λ⁺(s) and its generalised Jacobian on the branch partition of the
        Tresca solution s of the bounds g (see the module docstring)."""
        I = self.I
        lam = self.node_lambda(I.normal_force(self.w(s)))
        Phi = g - I.nu_F * np.maximum(lam, 0.0)
        nW, N = s.size, self.nodes.size
        D = np.zeros((nW, nW))
        c = np.zeros((nW, N))
        free = np.zeros(nW, bool)
        ns = self.slip_norms(s)
        tiny = 1e-6 * max(float(ns.max()) if ns.size else 0.0, 1e-300)
        for j, bl in enumerate(self.blocks):
            sk, nk = s[bl], ns[j]
            if eps > 0 and nk < eps:                        # Kikuchi-Oden stick branch
                D[np.ix_(bl, bl)] = g[j] / eps * np.eye(bl.size)
                c[bl, j] = sk / eps
            elif eps > 0 or nk > tiny:                      # sliding: t = g s/|s|
                sh = sk / nk
                D[np.ix_(bl, bl)] = g[j] * (np.eye(bl.size) - np.outer(sh, sh)) / nk
                c[bl, j] = sh
            else:                                           # Coulomb stick: s = 0
                continue
            free[bl] = True
        dsdg = np.zeros((nW, N))
        F = np.flatnonzero(free)
        if F.size:
            dsdg[F] = np.linalg.solve(self.A[np.ix_(F, F)] + D[np.ix_(F, F)], -c[F])
        dlam = self.Lam @ dsdg
        dlam = np.where((self.row_N >= 0)[:, None], dlam[np.maximum(self.row_N, 0)], 0.0)
        J = np.eye(N) - I.nu_F * (lam > 0)[:, None] * dlam
        return Phi, J

    def bounds(self, lam) -> np.ndarray:
        """g = ν_F λ⁺ per node of ``nodes``."""
        full = np.zeros(self.I.n_nodes)
        full[self.I.node_N] = lam
        return self.I.nu_F * np.maximum(full[self.nodes], 0.0)

    def slip_norms(self, s) -> np.ndarray:
        """|s_k| per node of :attr:`nodes`."""
        return np.array([np.linalg.norm(s[bl]) for bl in self.blocks])

    def solve(self, g, eps: float = 0.0, tol: float = 1e-9):
        """The minimiser s of the module docstring's problem for bounds g (per node) and ε (0:
        exact Coulomb/Tresca), and the interior-point record."""
        A, b = self.A, self.b()
        nW = A.shape[0]
        on = np.flatnonzero(g > 1e-14 * max(float(g.max()), 1e-300))
        dims = [1 + self.blocks[j].size for j in on]
        m = int(sum(dims))
        a_pos = np.zeros(nW, dtype=np.int64)
        r_pos = np.zeros(on.size, dtype=np.int64)
        o = 0
        for i, j in enumerate(on):
            r_pos[i] = o
            a_pos[self.blocks[j]] = o + 1 + np.arange(self.blocks[j].size)
            o += dims[i]
        free = np.ones(nW, bool)
        for j in on:
            free[self.blocks[j]] = False
        cone_T = np.flatnonzero(~free)
        free_T = np.flatnonzero(free)
        n_c = cone_T.size if eps > 0 else 0
        nx = m + n_c + free_T.size
        S = np.zeros((nW, nx))                    # s = S x
        S[cone_T, a_pos[cone_T]] = 1.0
        if n_c:
            S[cone_T, m + np.arange(n_c)] = 1.0
        S[free_T, m + n_c + np.arange(free_T.size)] = 1.0
        P = S.T @ A @ S
        q = S.T @ b
        q[r_pos] -= g[on]
        if n_c:
            gT = np.zeros(nW)
            for j in on:
                gT[self.blocks[j]] = g[j]
            P[m + np.arange(n_c), m + np.arange(n_c)] += gT[cone_T] / eps
        res = solve_socqp(P, q, dims, tol=tol)
        return S @ res.x, res


@dataclass
class FixedPoint:
    """The record of :func:`fixed_point`: the exact solution z (None if not found), the last
    Tresca iterate z_last (layout of the interface), the steps (one dict per fixed-point step),
    the Newton merits of the polishes, and the diagnosis of the last step (:func:`diagnose`)."""

    z: np.ndarray | None
    z_last: np.ndarray | None = None
    steps: list = field(default_factory=list)
    history: list = field(default_factory=list)
    newton_iterations: int = 0
    seconds: float = 0.0
    diagnosis: dict = field(default_factory=dict)
    message: str = ""


def diagnose(P: SlipProblem, s, g, rigid_sliding: bool = False) -> dict:
    """What a Tresca solution says about the existence of an equilibrium.

    Parameters
    ----------
    P : SlipProblem
    s, g : ndarray
        The Tresca solution (physical slips) and its bounds (per node).
    rigid_sliding : bool
        As established by :func:`fixed_point` (the slips of a fixed point without stick node
        grow like 1/δ as the spring δ is divided by 100).

    Returns
    -------
    dict
        ``stick_nodes`` (|s_k| below 1e-6 of the largest slip), ``spring_share`` δ Σ|s_k| / Σ g_k
        of the friction (small where friction holds the body), ``one_way`` (all slips of one
        sign, 2D), ``max_slip``, ``spring`` and ``rigid_sliding``.
    """
    ns = P.slip_norms(s)
    smax = float(ns.max()) if ns.size else 0.0
    stick = int(np.sum(ns <= 1e-6 * smax)) if smax > 0 else int(ns.size)
    gsum = float(np.sum(g))
    share = float(P.delta * np.sum(ns) / gsum) if gsum > 0 else np.inf
    one_way = bool(s.size and (np.all(s > 0) or np.all(s < 0))) if P.I.nW == P.nodes.size \
        else False
    return dict(stick_nodes=stick, spring_share=share, one_way=one_way, max_slip=smax,
                spring=P.spring, rigid_sliding=bool(rigid_sliding))


def fixed_point(I, polish, *, z_start=None, g0=None, eps: float = 0.0, max_steps: int = 60,
                spring: float = SPRING, trigger: float = 1e-2,
                P: SlipProblem | None = None) -> FixedPoint:
    """Semismooth Newton on the friction bounds with Newton polish (module docstring).

    Parameters
    ----------
    I : Interface
        The condensed interface problem (:mod:`shellfriction.models.model_b.interface`).
    polish : callable
        ``polish(z0) -> NewtonResult``: the exact Newton method from z0 (layout of ``I``: w or
        (w, t)).
    z_start, g0 : ndarray, optional
        The start: the bounds ``g0`` (per node), or ν_F λ⁺ of the slips ``z_start`` (w), or of
        the bonded solution.
    eps : float
        The Tresca problem: 0 exact Coulomb, > 0 Kikuchi–Oden's Huber function.
    max_steps : int
        The budget of fixed-point steps.
    spring : float
        The initial relative stiffness of the regularising spring.
    trigger : float
        Polish once the relative change of the bounds is below it (or the stick set repeats).
    P : SlipProblem, optional
        The slip problem of ``I`` if already built.

    Returns
    -------
    FixedPoint
        Never raises for non-convergence: ``z`` is None then, with the diagnosis of the last
        step.
    """
    t0 = time.perf_counter()
    P = P if P is not None else SlipProblem(I, spring)
    out = FixedPoint(None)
    g = _start_bounds(I, P, z_start, g0)

    def evaluate(gg):
        ss, rec = P.solve(gg, eps)
        Phi, J = P.residual(gg, ss, eps)
        return ss, rec, Phi, J

    def finish(message):
        out.seconds = time.perf_counter() - t0
        out.message = message
        return out

    s, rec, Phi, J = evaluate(g)
    prev_stick = last_polish = probe = None
    best = (np.inf, 0)
    for k in range(max_steps):
        scale = max(float(np.abs(g).max()), float(np.abs(g - Phi).max()), 1e-300)
        change = float(np.abs(Phi).max()) / scale
        if change < 0.1 * best[0]:
            best = (change, k)
        elif (best[0] < 1e-8 and k - best[1] >= 6) or k - best[1] >= 15:
            break                         # converged as far as the interior-point accuracy
            #                               allows, or no tenfold progress in 15 steps
        ns = P.slip_norms(s)
        stick = _stick_set(ns, eps)
        zf = _full(I, P.w(s))
        out.z_last = zf
        step = dict(step=k, ipm_iterations=rec.iterations, ipm_residual=rec.residual,
                    change=change, stick_nodes=len(stick), spring=P.spring,
                    merit=I.norm(I.residual(zf, jacobian=False)[0]))
        if change < 1e-8 and not stick and probe is None:
            probe = float(ns.max())
            if _spring_holds(P, s):
                out.diagnosis = diagnose(P, s, g, rigid_sliding=True)
                out.steps.append(step)
                return finish("the fixed point on the friction bounds ends in rigid sliding "
                              "(no stick node; the slips grow like 1/spring)")
        if _polish_wanted(stick, prev_stick, change, trigger, last_polish):
            nr = polish(zf)
            out.history += nr.history
            out.newton_iterations += nr.iterations
            step.update(polish=nr.iterations, polished=bool(nr.converged))
            if nr.converged:
                out.steps.append(step)
                out.z = nr.x
                out.diagnosis = diagnose(P, s, g)
                return finish(f"fixed point on the friction bounds: {k + 1} Tresca steps, "
                              f"Newton polish {nr.iterations} steps")
            last_polish = (stick, change)
        out.steps.append(step)
        prev_stick = stick
        if change < 1e-13:
            if P.spring / 100.0 < SPRING_MIN:
                break
            P.set_spring(P.spring / 100.0)
            prev_stick = last_polish = None
            s, rec, Phi, J = evaluate(g)
            continue
        step["update"], (g, s, rec, Phi, J) = _bounds_step(g, Phi, J, evaluate)
    out.diagnosis = diagnose(P, s, g)
    out.diagnosis["whole_sliding"] = bool(best[0] < 1e-8 and out.diagnosis["stick_nodes"] == 0)
    return finish(f"the fixed point on the friction bounds did not give an exact solution in "
                  f"{len(out.steps)} steps (last relative residual of the bounds "
                  f"{out.steps[-1]['change']:.2e}, spring {P.spring:.0e})")


def _start_bounds(I, P: SlipProblem, z_start, g0) -> np.ndarray:
    """The first bounds: ``g0``, or ν_F λ⁺ of the slips ``z_start`` (w), or of the bonded
    solution (w = 0)."""
    if g0 is not None:
        return np.asarray(g0, float)
    w = np.zeros(I.nW) if z_start is None else z_start
    return P.bounds(I.normal_force(w))


def _stick_set(ns, eps: float) -> tuple:
    """The stick nodes (of :attr:`SlipProblem.nodes`) of slip norms ``ns``: below ε
    (Kikuchi–Oden), or below 1e-6 of the largest slip (Coulomb)."""
    return tuple(np.flatnonzero(ns <= (eps if eps > 0 else 1e-6 * max(ns.max(), 1e-300))))


def _polish_wanted(stick, prev_stick, change, trigger, last_polish) -> bool:
    """Polish when the stick set repeats or the bounds change by less than ``trigger``, unless
    the same polish (``last_polish`` = (stick set, change) of the last failed one) failed with
    about these bounds."""
    failed_here = last_polish is not None and last_polish[0] == stick \
        and change > 1e-3 * last_polish[1]
    return (stick == prev_stick or change < trigger) and not failed_here


def _spring_holds(P: SlipProblem, s) -> bool:
    """Whether a fixed point without stick node is held by the regularising spring alone: with
    the friction forces t = b - A s of its Tresca solution fixed, the slips of the linear
    problem with the spring divided by 100 grow tenfold or more (the rigid sliding mode
    diverges as the spring vanishes)."""
    t_fr = P.b() - P.A @ s
    s_soft = np.linalg.solve(P.A0 + 0.01 * P.delta * np.eye(P.A0.shape[0]), P.b() - t_fr)
    return float(P.slip_norms(s_soft).max()) > 10.0 * float(P.slip_norms(s).max())


def _bounds_step(g, Phi, J, evaluate) -> tuple:
    """One update of the bounds: the Newton step in g (kept ≥ 0) with backtracking on |Φ|,
    else the best trial or the Picard step g - Φ. Returns (the kind of update, (g, s, rec, Φ,
    J) at the new bounds)."""
    r0 = float(np.linalg.norm(Phi))
    try:
        dg = np.linalg.solve(J, -Phi)
        ok = bool(np.all(np.isfinite(dg)))
    except np.linalg.LinAlgError:
        ok = False
    trials = []                                 # (|Phi|, kind, (g, s, rec, Phi, J))
    a = 1.0
    while ok and a >= 1.0 / 16.0:
        gt = np.maximum(g + a * dg, 0.0)
        trial = (gt, *evaluate(gt))
        trials.append((float(np.linalg.norm(trial[3])), f"newton {a:g}", trial))
        if trials[-1][0] <= (1.0 - 1e-4 * a) * r0:
            break
        a *= 0.5
    if not trials or min(t[0] for t in trials) > r0:
        gp = np.maximum(g - Phi, 0.0)
        trial = (gp, *evaluate(gp))
        trials.append((float(np.linalg.norm(trial[3])), "picard", trial))
    _, kind, state = min(trials, key=lambda t: t[0])
    return kind, state


def _full(I, w) -> np.ndarray:
    """The interface unknowns of ``I`` from the slips w: for Coulomb with the friction forces
    that carry the shear (:meth:`~shellfriction.models.model_b.interface.Interface.carried`)."""
    return np.concatenate([w, I.carried(w)]) if I.law == "coulomb" else w
