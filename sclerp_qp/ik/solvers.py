"""The QP backends of a row: DAQP called directly, any other qpsolvers backend through qpsolvers.

Every row QP here is ``min ½ dq^T H dq + c^T dq`` subject to a box ``lo <= dq <= hi`` and optional
general rows ``G dq <= h``.
"""

from __future__ import annotations

import warnings

import daqp
import numpy as np
import qpsolvers
from numpy.typing import NDArray

from ..errors import InvalidInputError, UnknownChoiceError

SOLVER_OPTIONS: dict[str, dict[str, object]] = {
    # ADMM stops at 1e-3 by default, which makes each step 30% wrong. (Polishing would print a
    # line to C stdout on every solve.)
    "osqp": {"eps_abs": 1e-9, "eps_rel": 1e-9, "polish": False, "max_iter": 20_000},
}
"""Options passed to a qpsolvers backend, by name."""

_NO_ROWS = [np.zeros((0, n)) for n in range(33)]
_SENSE = [np.zeros(n, dtype=np.intc) for n in range(33)]
_UNBOUNDED_BELOW = -1e30


def c_float(a: NDArray) -> NDArray:
    """``a`` as a C-contiguous float64 array (itself when it is one already)."""
    if a.dtype == np.float64 and a.flags.c_contiguous:
        return a
    return np.ascontiguousarray(a, dtype=np.float64)


def check_solver(solver: str) -> str:
    """Return ``solver`` if qpsolvers has it installed, else raise listing the installed ones."""
    if solver not in qpsolvers.available_solvers:
        raise UnknownChoiceError("QP solver", solver, qpsolvers.available_solvers)
    return solver


def check_rows(G: object, h: object, n: int, source: str) -> tuple[NDArray, NDArray]:
    """Return ``G dq <= h`` as float arrays of shapes (m, n) and (m,), else raise naming ``source``.

    The QP solvers are C code that reads ``G`` and ``h`` by the sizes they are told: a wrong shape
    would crash the process (``free(): invalid pointer``), so every caller checks first.

    Args:
        G: The constraint matrix, (m, n).
        h: The right-hand side, (m,).
        n: The number of joints (QP variables).
        source: What made the rows (a limit's name), for the message.

    Raises:
        InvalidInputError: For any other shape, a non-numeric or a NaN entry (``h`` may be +inf).
    """
    try:
        G = np.asarray(G, dtype=float)
        h = np.asarray(h, dtype=float)
    except (TypeError, ValueError) as exc:
        raise InvalidInputError(f"{source}: G and h must be numeric arrays ({exc})") from exc
    if G.ndim != 2 or G.shape[1] != n or h.shape != (G.shape[0],):
        raise InvalidInputError(
            f"{source}: the rows G dq <= h must have G of shape (m, {n}) and h of shape (m,) "
            f"for {n} joints, got G {G.shape} and h {h.shape}"
        )
    if not (np.all(np.isfinite(G)) and not np.any(np.isnan(h))):
        raise InvalidInputError(f"{source}: G must be finite and h free of NaN")
    return G, h


def solve_daqp(
    H: NDArray, c: NDArray, lo: NDArray, hi: NDArray, G: NDArray | None, h: NDArray | None
) -> NDArray | None:
    """DAQP called directly: the box as simple bounds, ``G dq <= h`` as general rows.

    The caller guarantees the shapes of H (n, n), c, lo and hi (n,); ``G`` and ``h`` are checked
    (:func:`check_rows`): DAQP reads raw buffers, and a wrong shape would crash the process
    rather than raise. (A strided or non-float array would be read as garbage: every array is
    made C-contiguous float64 here.)
    """
    H, c, lo, hi = c_float(H), c_float(c), c_float(lo), c_float(hi)
    n = H.shape[0]
    if G is None or (np.size(G) == 0 and np.size(h) == 0):
        A = _NO_ROWS[n] if n < len(_NO_ROWS) else np.zeros((0, n))
        bu, bl = hi, lo
    else:
        G, h = check_rows(G, h, n, "the QP's rows")
        A = np.ascontiguousarray(G, dtype=float)
        bu = np.concatenate([hi, np.asarray(h, dtype=np.float64)])
        bl = np.concatenate([lo, np.full(len(h), _UNBOUNDED_BELOW)])
    m = len(bu)
    sense = _SENSE[m] if m < len(_SENSE) else np.zeros(m, dtype=np.intc)
    x, _, exitflag, _ = daqp.solve(H, c, A, bu, bl, sense)
    return x if exitflag > 0 else None


def solve_box_qp(
    H: NDArray,
    c: NDArray,
    lo: NDArray,
    hi: NDArray,
    G: NDArray | None = None,
    h: NDArray | None = None,
    solver: str = "daqp",
) -> NDArray | None:
    """Solve the row QP with ``solver``; the solution clipped to the box, or None if none found.

    Clipping keeps a solver's tolerance (OSQP's ADMM) from carrying a row outside the limits.
    """
    if solver == "daqp":
        x = solve_daqp(H, c, lo, hi, G, h)
    else:
        with warnings.catch_warnings():  # qpsolvers' dense-to-sparse notes, osqp's deprecations
            warnings.simplefilter("ignore")
            x = qpsolvers.solve_qp(
                H, c, G=G, h=h, lb=lo, ub=hi, solver=solver, **SOLVER_OPTIONS.get(solver, {})
            )
    if x is None:
        return None
    return np.clip(x, lo, hi)
