r"""The sequential QP of one candidate path: Gauss-Newton QPs of the whole path in a trust region.

With rows ``q_0 = q_start`` (fixed), ``q_1 .. q_K`` and one free, monotone screw parameter per row
``0 <= tau_1 <= ... <= tau_K = 1``, the optimiser solves

.. math::

    \min_{q, \tau} \max_k \; c_k + \text{small mean, smoothness and goal terms}, \qquad
    c_k = |p_k(q_k) - p(\tau_k)| + w \, \angle(R(\tau_k)^T R_k(q_k))

subject to ``lower <= q_k <= upper`` and ``|q_k - q_{k-1}| <= step`` (per joint) on every row, and
optionally ``G (q_k - q_{k-1}) <= h`` with ``(G, h) = row_constraints(q_{k-1}, q_k - q_{k-1})``
(obstacle clearance rows, user limits). ``w = 0.1 m/rad`` keeps orientation in the objective:
minimising position alone trades it away. The last row is pulled to ``T_goal`` by a stiff penalty
(its ``tau`` is fixed at 1), so the goal configuration may slide along its self-motion.

Each iteration is one Gauss-Newton QP of the whole path: the pose error is linearised in ``q_k``
and ``tau_k`` (:mod:`.terms`); the largest ``c_k`` becomes an epigraph variable ``t`` with one
linearised row per waypoint, and the rows' norm curvature weighted by the epigraph rows'
multipliers of the previous QP (the Lagrangian's Hessian of the minimax) enters the objective; a
trust region on ``q`` and ``tau`` keeps the model honest (the step is accepted by the ratio of
actual to predicted decrease of the merit, recomputed by FK). The QP is sparse and banded (one
``(n+1)``-block a waypoint, coupled to its neighbours by the step and smoothness rows); its
index layout is built once per K and its sparsity pattern sorted once per candidate. Its backend
(:mod:`.qp_backends`) is set up once per candidate and its data updated in place.
"""

from __future__ import annotations

import functools
import math
import time

import numpy as np
import scipy.sparse as sp
from numpy.typing import NDArray

from .problem import OptimizerOptions, PathProblem
from .qp_backends import backend_for
from .tau import monotone_tau
from .terms import Terms, waypoint_terms

_MIN_SCALE = 2e-5  # the smallest error scale s the weights are relative to (m)
_STEP_MARGIN = 0.995  # the QP keeps each step this fraction of the bound (OSQP's tolerance)
_VIOLATION = 10.0  # the exact penalty on an extra row's violation, per metre-equivalent

_FINE_MIN_RADIUS = 0.03  # the smallest trust region a refined path starts with


class Sqp:
    """The sequential-QP state of one candidate path of K waypoints (q_start not counted).

    Variables of the QP (the step ``delta`` from the iterate): one block ``[dq_k (n), dtau_k]``
    per waypoint (the last ``dtau`` fixed at 0), then the epigraph ``t`` (m), then with extra rows
    one slack per waypoint. The objective, in metres, is ``t`` plus the mean term (weights
    relative to the current largest error), the smoothness term and, with extra rows, the exact
    penalty of their slacks; the merit of the ratio test is the same with the true errors.
    """

    def __init__(
        self,
        problem: PathProblem,
        q_start: NDArray,
        rows: NDArray,
        opts: OptimizerOptions,
        step_scale: float = 1.0,
        tau: NDArray | None = None,
    ) -> None:
        self.problem, self.opts, self.q_start = problem, opts, q_start
        self._W = np.repeat([1.0, problem.orientation_weight], 3)  # |W e_k| weighs e_k like c_k
        self.K, self.n = rows.shape
        self.step = _STEP_MARGIN * step_scale * problem.step
        self.Q = rows.copy()
        self.tau = monotone_tau(problem, rows) if tau is None else np.array(tau, dtype=float)
        self.tau[-1] = 1.0
        self.radius = opts.trust_region
        self.lam = np.zeros(self.K)  # multipliers of the epigraph rows (sum 1 once solved)
        self.solves = 0
        self._backend = backend_for(opts.solver)
        self._shape: tuple | None = None
        self.terms = waypoint_terms(self.problem, self.Q, self.tau)
        self.worst = float(self.terms.c.max())
        self.best_rows = self.rows_with_start
        self._build_constant()

    def warm_start(self, coarse: Sqp) -> None:
        """Start from a screened path's trust region and its epigraph multipliers.

        A refined path is the screened one upsampled, so the screened path's trust region (at
        least ``_FINE_MIN_RADIUS``) and multipliers ``lambda`` (spread over the finer rows, same
        sum) fit it: the first QPs get the minimax's curvature ``sum_k lambda_k C_k`` instead of
        none, and do not waste their retries on a radius the screening already shrank.
        """
        self.radius = min(self.opts.trust_region, max(coarse.radius, _FINE_MIN_RADIUS))
        lam = upsample(np.concatenate([[0.0], coarse.lam])[:, None], self.K)[:, 0]
        if lam.sum() > 0.0:
            self.lam = lam * (coarse.lam.sum() / lam.sum())

    @property
    def rows_with_start(self) -> NDArray:
        return np.vstack([self.q_start, self.Q])

    # -- the model ---------------------------------------------------------------------------

    def _weights(self, scale: float) -> NDArray:
        """Per-waypoint weight of ``|W e_k|^2`` (1/m): relative to the error scale."""
        a = np.full(self.K, self.opts.mean_weight / (self.K * scale))
        a[-1] = self.opts.goal_weight / scale
        return a

    def _second_differences(self, Q: NDArray) -> NDArray:
        full = np.vstack([self.q_start, Q])
        return full[2:] - 2.0 * full[1:-1] + full[:-2]

    def _merit(self, terms: Terms, Q: NDArray, violation: float, scale: float) -> float:
        We = terms.e * self._W
        return float(
            terms.c.max()
            + 0.5 * np.sum(self._weights(scale) * np.sum(We**2, axis=1))
            + 0.5 * self.opts.smooth_weight * scale * np.sum(self._second_differences(Q) ** 2)
            + _VIOLATION * violation
        )

    # -- the QP's structure ------------------------------------------------------------------

    def _build_constant(self) -> None:
        self.t_index = self.K * (self.n + 1)
        (
            self._P_rows_bd,
            self._P_cols_bd,
            self._iu,
            self._ju,
            self._P_rows_s,
            self._P_cols_s,
            self._P_vals_s,
            self._D,
        ) = _constant_structure(self.K, self.n, self.opts.smooth_weight)
        self._Dt = self._D.T  # D^T (CSR), formed once: scipy's transpose costs ~0.4 ms a call
        self._patterns: dict = {}

    def _matrix(self, key: tuple, rows: NDArray, cols: NDArray, vals: NDArray, nc: int, nr: int):
        """The CSC matrix of COO triplets, the pattern sorted once per ``key`` (same layout)."""
        pattern = self._patterns.get(key)
        if pattern is None:
            pattern = self._patterns[key] = _Pattern(rows, cols, nc, nr)
        return pattern.matrix(vals)

    def _qp(self, terms: Terms, scale: float, G_rows: list | None):
        """The QP data (P, q, A, and the bounds' constant part) at the current iterate."""
        K, n = self.K, self.n
        b = n + 1
        nv = self.t_index + 1 + (K if G_rows is not None else 0)
        a = self._weights(scale)
        WM = terms.M * self._W[None, :, None]
        H = a[:, None, None] * np.einsum("kij,kil->kjl", WM, WM)
        H += self.lam[:, None, None] * terms.C  # the Lagrangian's curvature of the largest rows
        H[:, np.arange(n), np.arange(n)] += 1e-4 * a[0]
        H[:, n, n] += 1e-4 * a[0]
        H[-1, n, :] = H[-1, :, n] = 0.0
        H[-1, n, n] = 1.0  # the last tau is fixed; keep P's pattern
        P_vals = np.concatenate([H[:, self._iu, self._ju].ravel(), scale * self._P_vals_s])
        P_rows = np.concatenate([self._P_rows_bd, self._P_rows_s])
        P_cols = np.concatenate([self._P_cols_bd, self._P_cols_s])
        P = self._matrix(("P", nv), P_rows, P_cols, P_vals, nv, nv)
        lin = np.zeros(nv)
        grad = a[:, None] * np.einsum("kij,ki->kj", WM, terms.e * self._W)
        # Smoothness: 0.5 s |D (Q + dQ) + d0|^2 with d0 the q_start column's part.
        r0 = self._second_differences(self.Q)
        gs = self.opts.smooth_weight * scale * np.asarray(self._Dt @ r0)
        grad[:, :n] += gs
        grad[-1, n] = 0.0
        lin[: K * b] = grad.ravel()
        lin[self.t_index] = 1.0
        # A: identity (boxes), steps, tau order, epigraph, extra rows.
        rows, cols, vals = [np.arange(nv)], [np.arange(nv)], [np.ones(nv)]
        qidx = (np.arange(K)[:, None] * b + np.arange(n)[None]).ravel()  # dq_k,j
        r = nv
        rows += [r + np.arange(K * n), r + np.arange(n, K * n)]
        cols += [qidx, qidx[:-n] if K > 1 else qidx[:0]]
        vals += [np.ones(K * n), -np.ones((K - 1) * n)]
        r += K * n
        tidx = np.arange(K) * b + n
        rows += [r + np.arange(K - 1), r + np.arange(K - 1)]
        cols += [tidx[1:], tidx[:-1]]
        vals += [np.ones(K - 1), -np.ones(K - 1)]
        r += K - 1
        blk = (np.arange(K)[:, None] * b + np.arange(b)[None]).ravel()
        rows += [r + np.repeat(np.arange(K), b), r + np.arange(K)]
        cols += [blk, np.full(K, self.t_index)]
        vals += [terms.g.ravel(), -np.ones(K)]
        r += K
        extra_l, extra_u = [], []
        if G_rows is not None:
            d = np.diff(self.rows_with_start, axis=0)
            for k, (G, h) in enumerate(G_rows):
                m = len(h)
                if m == 0:
                    continue
                rr = r + np.repeat(np.arange(m), n)
                cc = np.tile(np.arange(n), m) + k * b
                rows.append(rr)
                cols.append(cc)
                vals.append(G.ravel())
                if k > 0:
                    rows.append(rr)
                    cols.append(cc - b)
                    vals.append(-G.ravel())
                rows.append(r + np.arange(m))
                cols.append(np.full(m, self.t_index + 1 + k))
                vals.append(-np.ones(m))
                extra_l.append(np.full(m, -np.inf))
                extra_u.append(h - G @ d[k])
                r += m
        key = ("A", nv, r, None if G_rows is None else tuple(len(h) for _, h in G_rows))
        coo = (np.concatenate(rows), np.concatenate(cols), np.concatenate(vals))
        A = self._matrix(key, *coo, nv, r)
        extra = (
            (np.concatenate(extra_l), np.concatenate(extra_u)) if extra_l else (np.zeros(0),) * 2
        )
        return P, lin, A, nv, extra

    def _bounds(self, terms: Terms, radius: float, nv: int, extra) -> tuple[NDArray, NDArray]:
        K, n = self.K, self.n
        b = n + 1
        pb = self.problem
        lo = np.empty((K, b))
        hi = np.empty((K, b))
        lo[:, :n] = np.maximum(pb.lower - self.Q, -radius)
        hi[:, :n] = np.minimum(pb.upper - self.Q, radius)
        rt = 0.5 * radius
        lo[:, n] = np.maximum(-self.tau, -rt)
        hi[:, n] = np.minimum(1.0 - self.tau, rt)
        lo[-1, n] = hi[-1, n] = 0.0
        l_box = np.concatenate([lo.ravel(), [0.0], np.zeros(nv - self.t_index - 1)])
        u_box = np.concatenate([hi.ravel(), [np.inf], np.full(nv - self.t_index - 1, np.inf)])
        d = np.diff(self.rows_with_start, axis=0)
        l_step = (-self.step - d).ravel()
        u_step = (self.step - d).ravel()
        l_tau = self.tau[:-1] - self.tau[1:]
        u_tau = np.full(K - 1, np.inf)
        l_epi = np.full(K, -np.inf)
        u_epi = -terms.c
        return (
            np.concatenate([l_box, l_step, l_tau, l_epi, extra[0]]),
            np.concatenate([u_box, u_step, u_tau, u_epi, extra[1]]),
        )

    # -- the iteration -----------------------------------------------------------------------

    def _extra_rows(self, rows_with_start: NDArray) -> tuple[list | None, float]:
        """Each step's extra rows (at the row before) and the sum of the steps' violations."""
        fn = self.problem.row_constraints
        if fn is None:
            return None, 0.0
        out, total = [], 0.0
        d = np.diff(rows_with_start, axis=0)
        for k in range(self.K):
            got = fn(rows_with_start[k], d[k])
            if got is None:
                G, h = np.zeros((0, self.n)), np.zeros(0)
            else:
                G, h = np.atleast_2d(np.asarray(got[0], float)), np.asarray(got[1], float)
                if len(h):
                    total += max(0.0, float(np.max(G @ d[k] - h)))
            out.append((G, h))
        return out, total

    def run(self, iterations: int, deadline: float = math.inf) -> None:
        """Up to ``iterations`` accepted or rejected trust-region steps, none started after
        ``deadline`` (``time.perf_counter()`` seconds)."""
        G_rows, violation = self._extra_rows(self.rows_with_start)
        history = [self.worst]
        for _ in range(iterations):
            if time.perf_counter() >= deadline:
                return
            scale = max(float(self.terms.c.max()), _MIN_SCALE)
            merit = self._merit(self.terms, self.Q, violation, scale)
            P, lin, A, nv, extra = self._qp(self.terms, scale, G_rows)
            lin_full = lin.copy()
            if G_rows is not None:
                lin_full[self.t_index + 1 :] = _VIOLATION
            signature = (nv, A.shape, None if G_rows is None else tuple(len(h) for _, h in G_rows))
            accepted = False
            for attempt in range(4):
                lo, hi = self._bounds(self.terms, self.radius, nv, extra)
                x = self._solve(P, lin_full, A, lo, hi, signature, fresh=attempt == 0)
                if x is None:
                    self.radius *= 0.3
                    continue
                delta = x[: self.t_index].reshape(self.K, self.n + 1)
                dQ, dtau = delta[:, : self.n], delta[:, self.n]
                model = self._model(self.terms, dQ, dtau, scale, x, G_rows)
                predicted = merit - model
                if predicted <= 1e-4 * merit:
                    return  # converged: the model sees no decrease
                Q = np.clip(self.Q + dQ, self.problem.lower, self.problem.upper)
                tau = np.clip(self.tau + dtau, 0.0, 1.0)
                tau = np.maximum.accumulate(tau)
                tau[-1] = 1.0
                terms = waypoint_terms(self.problem, Q, tau)
                G_new, violation_new = self._extra_rows(np.vstack([self.q_start, Q]))
                actual = merit - self._merit(terms, Q, violation_new, scale)
                ratio = actual / predicted
                if ratio > 0.1:
                    self.Q, self.tau, self.terms = Q, tau, terms
                    epi = nv + self.K * self.n + self.K - 1
                    self.lam = np.maximum(self._duals[epi : epi + self.K], 0.0)
                    G_rows, violation = G_new, violation_new
                    big = float(np.abs(dQ).max()) > 0.8 * self.radius
                    if ratio > 0.75 and big:
                        self.radius = min(2.0 * self.radius, 1.0)
                    elif ratio < 0.25:
                        self.radius *= 0.5
                    accepted = True
                    break
                self.radius *= 0.3
            if violation <= 1e-9 and float(self.terms.c.max()) <= self.worst:
                self.worst = float(self.terms.c.max())
                self.best_rows = self.rows_with_start
            if not accepted or self.radius < 1e-6:
                return
            history.append(self.worst)
            if len(history) > 2 and history[-3] - history[-1] <= self.opts.stall * history[-1]:
                return  # stalled: two iterations gained less than ``stall`` of the error

    def _model(self, terms: Terms, dQ, dtau, scale, x, G_rows) -> float:
        delta = np.concatenate([dQ, dtau[:, None]], axis=1)
        c_lin = terms.c + np.sum(terms.g * delta, axis=1)
        e_lin = terms.e + np.einsum("kij,kj->ki", terms.M, delta)
        r = self._second_differences(self.Q + dQ)
        slack = 0.0
        if G_rows is not None:
            slack = float(np.sum(np.maximum(x[self.t_index + 1 :], 0.0)))
        return float(
            max(float(c_lin.max()), 0.0)
            + 0.5 * float(np.einsum("k,kj,kjl,kl->", self.lam, delta, terms.C, delta))
            + 0.5 * np.sum(self._weights(scale) * np.sum((e_lin * self._W) ** 2, axis=1))
            + 0.5 * self.opts.smooth_weight * scale * np.sum(r**2)
            + _VIOLATION * slack
        )

    def _solve(self, P, lin, A, lo, hi, signature: tuple, fresh: bool) -> NDArray | None:
        """Solve by the candidate's backend (set up again only when the pattern changes)."""
        self.solves += 1
        new = signature != self._shape
        self._shape = signature
        got = self._backend.solve(P, lin, A, lo, hi, len(lin), new, fresh)
        if got is None:
            return None
        x, self._duals = got
        return x


@functools.lru_cache(maxsize=32)
def _constant_structure(K: int, n: int, smooth_weight: float) -> tuple:
    """The QP's fixed index layout for K waypoints of n joints (shared by every candidate).

    P: a dense upper triangle per ``(n+1)``-block, plus the smoothness couplings of each joint
    (``D`` the second-difference operator over the waypoints, ``q_start`` column dropped).
    """
    b = n + 1
    iu, ju = np.triu_indices(b)
    blocks = np.arange(K)[:, None] * b
    rows_bd = (blocks + iu[None]).ravel()
    cols_bd = (blocks + ju[None]).ravel()
    D = sp.diags([1.0, -2.0, 1.0], [0, 1, 2], shape=(K - 1, K + 1)).tocsc()[:, 1:]
    if K < 2:
        D = sp.csc_matrix((0, K))
    S = sp.kron(D.T @ D, sp.eye(n)).tocoo()  # over the q's only, (K n) x (K n)
    keep = S.row <= S.col
    qi = lambda r: (r // n) * b + r % n  # noqa: E731
    vals_s = smooth_weight * S.data[keep]
    return rows_bd, cols_bd, iu, ju, qi(S.row[keep]), qi(S.col[keep]), vals_s, D


class _Pattern:
    """A CSC sparsity pattern of COO triplets: sorted once, filled often.

    Duplicates are summed and stored zeros kept, so the pattern is fixed and OSQP can update
    its matrices in place.
    """

    def __init__(self, rows: NDArray, cols: NDArray, n_cols: int, n_rows: int) -> None:
        key = cols.astype(np.int64) * n_rows + rows
        uniq, self.inv = np.unique(key, return_inverse=True)
        self.size = len(uniq)
        self.indices = (uniq % n_rows).astype(np.int32)
        self.indptr = np.searchsorted(uniq // n_rows, np.arange(n_cols + 1)).astype(np.int32)
        self.shape = (n_rows, n_cols)

    def matrix(self, vals: NDArray) -> sp.csc_matrix:
        data = np.bincount(self.inv, weights=vals, minlength=self.size)
        return sp.csc_matrix((data, self.indices, self.indptr), shape=self.shape, copy=False)


def upsample(rows: NDArray, K: int) -> NDArray:
    """K rows after ``rows[0]`` by linear interpolation in the row index of ``rows``, (K, n)."""
    x = np.linspace(0.0, 1.0, len(rows))
    xs = np.linspace(0.0, 1.0, K + 1)[1:]
    return np.stack([np.interp(xs, x, rows[:, j]) for j in range(rows.shape[1])], axis=1)
