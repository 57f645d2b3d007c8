r"""Refine the waypoint configurations of a whole path at once: sequential sparse QPs over every
waypoint's self-motion, the joint limits hard, the waypoint steps and the clearance as exact
penalties.

At the current configurations ``q_i`` (i = 0..N-1) each waypoint's step is
``x_i = x0_i + V_i z_i``: ``x0_i = J_i⁺ e_i`` the least step back onto its pose (``e_i`` the
world-frame pose error ``[dp; dω]``, ``J_i`` the point Jacobian, both weighted as the batched
IK's) and ``V_i`` an orthonormal basis of ``J_i``'s null space, so that the variables ``z_i``
move the redundancy alone (k = n - 6 of them a waypoint for a redundant arm; without redundancy
there is nothing to refine). Each QP is

.. math::

    \min_{z, s}\; \tfrac{w_s}{2} \sum_i |\Delta_i|^2 + \tfrac{\lambda}{2} |z|^2
        + \rho \sum s \quad \text{s.t.} \quad lower \le q_i + x_i \le upper,\; |z_i| \le r,

    |\Delta_i| \le \mathrm{step} + s, \qquad
    d_k + \nabla d_k \cdot x_i \ge c + \mathrm{margin} - s, \qquad s \ge 0,

with ``Δ_i = q_{i+1} + x_{i+1} - q_i - x_i`` (the waypoint step, CppFlow's mjac, per joint) and a
row for every watched geom pair closer than ``c + a`` at a waypoint (``d_k`` its distance,
``∇d_k`` its gradient, :meth:`~.clearance.BatchClearance.field`). The slacks ``s`` make every QP
feasible; with ``ρ`` far above the motion's weight they are 0 wherever the rows can hold. After
each QP a few batched Gauss-Newton steps (:func:`~.waypoint_ik.converge`) put every waypoint back
on its pose; the iterations stop when every waypoint is on its pose, inside its steps and clear,
or after ``iterations`` QPs. The QP is sparse and banded (PIQP, a sparse interior-point method).
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
import scipy.sparse as sp
from numpy.typing import NDArray

from ...ik.batch_ik import LSQ_ORIENTATION_WEIGHT
from ...robot.poe import PoeChain
from .clearance import BatchClearance
from .waypoint_ik import Tolerances, converge, pose_errors, pose_jacobians

SMOOTH_WEIGHT = 1.0
"""``w_s``: the joint motion between waypoints (rad⁻²)."""

REGULARISATION = 1e-6
"""``λ``: a small pull toward no step."""

PENALTY = 1e5
"""``ρ``: the exact penalty of a soft row's slack (per m or rad)."""


class RefineSettings(NamedTuple):
    """How :func:`refine` works.

    Attributes:
        step: (n,) the largest change of each joint between consecutive waypoints.
        clearance: The distance every watched pair keeps (m).
        position_tolerance: Each waypoint within this position error (m).
        orientation_tolerance: And this orientation error (rad).
        margin: The clearance rows keep this much more (m), for the linearisation.
        active: Pairs closer than ``clearance + active`` get rows (m).
        radius: The trust region (rad or m a joint).
        iterations: The most QPs.
        fixed_first: Keep ``q_0`` (a path from a given start).
    """

    step: NDArray
    clearance: float
    position_tolerance: float
    orientation_tolerance: float
    margin: float = 2e-3
    active: float = 0.03
    radius: float = 0.15
    iterations: int = 8
    fixed_first: bool = False


class Refined(NamedTuple):
    """The refined configurations and what still fails.

    Attributes:
        q: (N, n) the waypoint configurations.
        reached: (N,) each waypoint within the tolerances (by the chain's FK).
        clearance: (N,) each waypoint's smallest watched distance (m; inf without pairs).
        steps: (N - 1,) the largest joint change between waypoints, as a fraction of ``step``.
        qps: The QPs solved.
    """

    q: NDArray
    reached: NDArray
    clearance: NDArray
    steps: NDArray
    qps: int

    def valid(self, clearance: float) -> bool:
        """True if every waypoint is reached and clear and every step within its bound."""
        return bool(
            self.reached.all()
            and (self.clearance >= clearance).all()
            and (self.steps <= 1.0 + 1e-9).all()
        )


def refine(
    chain: PoeChain,
    lower: NDArray,
    upper: NDArray,
    poses: NDArray,
    Q: NDArray,
    settings: RefineSettings,
    clear: BatchClearance | None = None,
) -> Refined:
    """Refine the waypoint configurations ``Q`` (N, n) of the path ``poses`` (N, 4, 4)."""
    Q = np.clip(np.array(Q, dtype=float), lower, upper)
    polish = Tolerances(settings.position_tolerance, settings.orientation_tolerance)
    qps = 0
    while True:
        terms = _terms(chain, poses, Q, settings, clear)
        done = Refined(Q, terms.reached, terms.smallest, terms.steps, qps)
        if done.valid(settings.clearance) or qps >= settings.iterations:
            return done
        x = _step(terms, Q, lower, upper, settings)
        qps += 1
        if x is None:
            return done
        moved = np.clip(Q + x, lower, upper)
        Q, _ = converge(chain, lower, upper, poses, moved, polish)
        if settings.fixed_first:
            Q[0] = done.q[0]


class _Terms(NamedTuple):
    """The linearisation of a path at its current configurations."""

    J: NDArray  # (N, 6, n) point Jacobians
    e: NDArray  # (N, 6) pose errors [dp; dω]
    reached: NDArray  # (N,)
    d: NDArray | None  # (N, m) pair distances
    grad: NDArray | None  # (N, m, n)
    smallest: NDArray  # (N,)
    steps: NDArray  # (N - 1,) largest |Δq_j| / step_j


def _terms(
    chain: PoeChain,
    poses: NDArray,
    Q: NDArray,
    settings: RefineSettings,
    clear: BatchClearance | None,
) -> _Terms:
    T, J = pose_jacobians(chain, Q)
    e = pose_errors(T, poses)
    reached = (np.linalg.norm(e[:, :3], axis=1) <= settings.position_tolerance) & (
        np.linalg.norm(e[:, 3:], axis=1) <= settings.orientation_tolerance
    )
    d = grad = None
    smallest = np.full(len(Q), np.inf)
    if clear is not None:
        d, grad = clear.field(Q, settings.clearance + settings.active)
        if d.shape[1]:
            smallest = d.min(axis=1)
    steps = (np.abs(np.diff(Q, axis=0)) / settings.step).max(axis=1, initial=0.0)
    return _Terms(J, e, reached, d, grad, smallest, steps)


def _step(
    terms: _Terms, Q: NDArray, lower: NDArray, upper: NDArray, settings: RefineSettings
) -> NDArray | None:
    """The QP's step (N, n) (module docstring), or None if PIQP finds none.

    Each waypoint's step is ``x_i = x0_i + V_i z_i``: ``x0_i = J_i⁺ e_i`` the least step back
    onto its pose and ``V_i`` (n, k) an orthonormal basis of ``J_i``'s null space (k = n - 6 for
    a redundant arm at a regular configuration), so the QP's variables are the ``z_i``: the
    self-motion of every waypoint. Without redundancy there is nothing to refine (None).
    """
    import piqp

    N, n = Q.shape
    w = np.array([1.0, 1.0, 1.0] + [LSQ_ORIENTATION_WEIGHT] * 3)
    J = terms.J * w[None, :, None]
    U, sv, Vt = np.linalg.svd(J)  # (N, 6, 6), (N, 6), (N, n, n)
    rank = (sv > 1e-6 * sv[:, :1]).sum(axis=1)
    k = n - int(rank.max())
    if k <= 0:
        return None
    V = np.swapaxes(Vt[:, n - k :], 1, 2)  # (N, n, k): the null space where rank is full
    inv = np.where(sv > 1e-6 * sv[:, :1], 1.0 / np.maximum(sv, 1e-300), 0.0)
    x0 = np.einsum("nji,nj,nkj,nk->ni", Vt[:, : len(w)], inv, U, terms.e * w)
    nz = N * k
    r = settings.radius
    # x = x0 + B z with B block diagonal (N n, N k)
    B = sp.block_diag(list(V), format="csc")
    base = Q + x0  # the configurations the z move from
    D = sp.diags([-np.ones(N * n - n), np.ones(N * n - n)], [0, n], shape=(N * n - n, N * n))
    DB = (D @ B).tocsc()
    P = SMOOTH_WEIGHT * (DB.T @ DB) + REGULARISATION * sp.eye(nz)
    c = SMOOTH_WEIGHT * (DB.T @ (D @ base.ravel()))
    # limits (hard): lower <= base + V z <= upper, widened to hold z = 0 where ``base`` is out
    hard, hard_lo, hard_hi = (
        B,
        np.minimum((lower - base).ravel(), 0.0),
        np.maximum((upper - base).ravel(), 0.0),
    )
    # soft rows, each with a slack s >= 0 at PENALTY a unit: the steps |Δbase + Δ(V z)| <= step
    # and the clearance d + g·(x0 + V z) >= c + margin
    delta = np.diff(base, axis=0).ravel()
    bound = np.tile(settings.step, N - 1)
    soft, soft_lo, soft_hi = [DB], [-bound - delta], [bound - delta]
    if terms.d is not None:
        want = settings.clearance + settings.margin
        i, j = np.nonzero(terms.d < settings.clearance + settings.active)
        if i.size:
            g = terms.grad[i, j]
            gz = np.einsum("kn,knz->kz", g, V[i])
            need = want - terms.d[i, j] - np.einsum("kn,kn->k", g, x0[i])
            cols = (i[:, None] * k + np.arange(k)).ravel()
            soft.append(
                sp.csc_matrix(
                    (gz.ravel(), (np.repeat(np.arange(i.size), k), cols)), shape=(i.size, nz)
                )
            )
            soft_lo.append(need)
            soft_hi.append(np.full(i.size, np.inf))
    S = sp.vstack(soft, format="csc")
    ns = S.shape[0]
    s_lo, s_hi = np.concatenate(soft_lo), np.concatenate(soft_hi)
    # variables [z, s]; rows: hard limits, S z + s >= s_lo, S z - s <= s_hi (finite sides only)
    I_s = sp.eye(ns, format="csc")
    upper_side = np.flatnonzero(np.isfinite(s_hi))
    G = sp.vstack(
        [
            sp.hstack([hard, sp.csc_matrix((hard.shape[0], ns))]),
            sp.hstack([S, I_s]),
            sp.hstack([S[upper_side], -I_s[upper_side]]),
        ],
        format="csc",
    )
    lo = np.concatenate([hard_lo, s_lo, np.full(upper_side.size, -np.inf)])
    hi = np.concatenate([hard_hi, np.full(ns, np.inf), s_hi[upper_side]])
    P = sp.block_diag([P, sp.csc_matrix((ns, ns))], format="csc")
    c = np.concatenate([c, np.full(ns, PENALTY)])
    z_lo = np.concatenate([np.full(nz, -r), np.zeros(ns)])
    z_hi = np.concatenate([np.full(nz, r), np.full(ns, np.inf)])
    if settings.fixed_first:
        z_lo[:k] = z_hi[:k] = 0.0
        x0[0] = 0.0  # the first waypoint does not move at all
    solver = piqp.SparseSolver()
    solver.settings.verbose = False
    solver.settings.eps_abs, solver.settings.eps_rel = 1e-7, 1e-8
    solver.setup(sp.triu(P, format="csc"), c, None, None, G, lo, hi, z_lo, z_hi)
    status = solver.solve()
    if status not in (piqp.PIQP_SOLVED, piqp.PIQP_MAX_ITER_REACHED):
        return None
    z = np.asarray(solver.result.x)[:nz]
    if not np.all(np.isfinite(z)):
        return None
    return x0 + np.einsum("nik,nk->ni", V, z.reshape(N, k))
