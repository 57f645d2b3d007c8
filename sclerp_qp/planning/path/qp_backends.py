"""The whole-path optimiser's QP backends: one class a solver, set up once per candidate.

A backend solves ``min 0.5 x'Px + q'x, lo <= Ax <= hi`` and is updated in place between the SQP's
QPs (a retry with a smaller trust region changes only the bounds). PIQP, a sparse proximal
interior-point method (a declared dependency), is the default: it solves each QP to ~1e-8 of the
optimum in ~13 iterations (multistage KKT factorisation of the banded system), in about the time
OSQP takes to stop at its 100-iteration cap, which it reaches on most of these QPs with a step
~1e-3 m-eq off the optimum. OSQP is the fallback: for a QP PIQP finds infeasible (OSQP's iterate
at the cap is then the step), and for the rest of a candidate once PIQP fails otherwise or is not
installed. The SQP's ratio test judges every step, so an inexact QP solution costs a retry, not a
wrong path.
"""

from __future__ import annotations

import functools
from typing import Protocol

import numpy as np
import osqp


class QpBackend(Protocol):
    """One candidate's QP solver: set up on the first QP (or a new pattern), then updated.

    ``solve(P, q, A, lo, hi, nv, new, fresh)`` takes the QP ``min 0.5 x'Px + q'x, lo <= Ax <= hi``
    (``P`` its upper triangle, CSC; the first ``nv`` rows of ``A`` the identity, the variables'
    boxes), ``new`` if the sparsity pattern changed (set up again), ``fresh`` if ``P``, ``q``
    and ``A`` changed (else only the bounds did: a trust-region retry). It returns ``(x, y)``,
    the step and the multipliers of A's rows in OSQP's sign convention (> 0 at an active upper
    bound), or None if it has no usable step.
    """

    name: str

    def solve(self, P, q, A, lo, hi, nv: int, new: bool, fresh: bool):
        """The step and multipliers ``(x, y)``, or None (see the class docstring)."""
        ...


_OSQP = {
    "verbose": False,
    "eps_abs": 1e-4,
    "eps_rel": 1e-4,
    "max_iter": 100,
    "polishing": True,
    "warm_starting": True,
    "adaptive_rho": True,
    "check_termination": 10,
}

_USABLE = ("solved", "solved inaccurate", "maximum iterations reached")
"""OSQP outcomes whose iterate is a usable step (the ratio test judges it by FK anyway)."""


class OsqpBackend:
    """OSQP (ADMM), warm-started, to a moderate accuracy (it stops at 100 iterations)."""

    name = "osqp"

    def __init__(self) -> None:
        self._solver: osqp.OSQP | None = None

    def solve(self, P, q, A, lo, hi, nv: int, new: bool, fresh: bool):
        if self._solver is None or new:
            self._solver = osqp.OSQP()
            self._solver.setup(P, q, A, lo, hi, **_OSQP)
        elif fresh:
            self._solver.update(q=q, l=lo, u=hi, Px=P.data, Ax=A.data)
        else:  # only the bounds change: OSQP does not refactor
            self._solver.update(l=lo, u=hi)
        res = self._solver.solve(raise_error=False)
        if res.info.status not in _USABLE or res.x is None:
            return None
        x = np.asarray(res.x)
        return (x, np.asarray(res.y)) if np.all(np.isfinite(x)) else None


_PIQP = {"eps_abs": 1e-6, "eps_rel": 1e-7, "preconditioner_iter": 3, "verbose": False}


class PiqpBackend:
    """PIQP (a sparse proximal interior point method), to near-exact accuracy in ~13 iterations.

    The identity rows of ``A`` become PIQP's variable bounds and the rest its inequality rows
    ``h_l <= G x <= h_u``; its banded KKT system is factorised by the multistage solver.
    """

    name = "piqp"

    def __init__(self) -> None:
        import piqp  # optional: OSQP is the fallback

        self._piqp = piqp
        self._solver = None

    def solve(self, P, q, A, lo, hi, nv: int, new: bool, fresh: bool):
        piqp = self._piqp
        if self._solver is None or new:
            self._solver = piqp.SparseSolver()
            for key, value in _PIQP.items():
                setattr(self._solver.settings, key, value)
            self._solver.settings.kkt_solver = piqp.KKTSolver.sparse_multistage
            G = A[nv:].tocsc()
            self._solver.setup(P, q, None, None, G, lo[nv:], hi[nv:], lo[:nv], hi[:nv])
        elif fresh:
            G = A[nv:].tocsc()
            self._solver.update(P=P, c=q, G=G, h_l=lo[nv:], h_u=hi[nv:], x_l=lo[:nv], x_u=hi[:nv])
        else:
            self._solver.update(h_l=lo[nv:], h_u=hi[nv:], x_l=lo[:nv], x_u=hi[:nv])
        status = self._solver.solve()
        if status in (piqp.PIQP_PRIMAL_INFEASIBLE, piqp.PIQP_DUAL_INFEASIBLE):
            raise InfeasibleQP(str(status))
        if status not in (piqp.PIQP_SOLVED, piqp.PIQP_MAX_ITER_REACHED):
            raise RuntimeError(f"PIQP failed: {status}")
        r = self._solver.result
        x = np.array(r.x)
        if not np.all(np.isfinite(x)):
            return None
        y = np.concatenate([np.subtract(r.z_bu, r.z_bl), np.subtract(r.z_u, r.z_l)])
        return x, y


class InfeasibleQP(Exception):
    """A backend found this QP infeasible (e.g. step rows a coarse start breaks by more than the
    trust region allows)."""


class FallbackBackend:
    """``primary``; OSQP for a QP it finds infeasible, and for the rest of the candidate once it
    fails otherwise (raises).

    On an infeasible QP OSQP's iterate at its iteration cap is the step the optimiser had before
    PIQP (the ratio test judges it), where None would shrink the trust region, which cannot
    help step rows broken by more than it.
    """

    def __init__(self, primary: QpBackend) -> None:
        self.primary, self.fallback = primary, OsqpBackend()
        self.name = primary.name
        self.failed = False

    def solve(self, P, q, A, lo, hi, nv: int, new: bool, fresh: bool):
        if not self.failed:
            try:
                return self.primary.solve(P, q, A, lo, hi, nv, new, fresh)
            except InfeasibleQP:  # this QP only
                return OsqpBackend().solve(P, q, A, lo, hi, nv, True, True)
            except Exception:  # any other failure of the primary: OSQP takes over
                pass
            self.failed = True
            self.name = self.fallback.name
            new = True
        return self.fallback.solve(P, q, A, lo, hi, nv, new, fresh)


@functools.cache
def piqp_available() -> bool:
    """True if PIQP imports (it is then the default backend)."""
    try:
        import piqp  # noqa: F401
    except ImportError:
        return False
    return True


def backend_for(solver: str) -> QpBackend:
    """A fresh backend for one candidate (``solver`` one of :data:`~.problem.SOLVERS`)."""
    if solver == "osqp" or not piqp_available():
        return OsqpBackend()
    return FallbackBackend(PiqpBackend())
