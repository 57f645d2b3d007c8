"""The columns of ``bench plan``: each planner compared, run on one case.

A column is a :data:`Runner`, ``(robot, q_start, T_goal) -> Run``: the rows it planned, its own
claim and the time it took; :mod:`.scoring` judges the rows.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from typing import NamedTuple

from numpy.typing import NDArray

from ...planning.planner import plan
from ...robot.robot import Robot
from .stock_mink import stock_mink_path

ROW_REPAIRS = ("null_space", "damped", "blend", "joint_space")
"""The repairs of the planner before the whole-path repair (``repairs=ROW_REPAIRS``)."""

COLUMNS = ("pinv", "qp (daqp)", "qp (row repairs)", "qp (osqp)", "mink loop")
"""The planners compared, in table order; ``qp (row repairs)`` is qp (daqp) without the ``path``
repair, the planner as it was before it (the before-and-after of the global moves)."""

BASELINE = "mink loop"
"""The column the time ratios divide by."""


class Run(NamedTuple):
    """What a column returns on one case (figures are recomputed from ``rows`` by :func:`score`).

    Attributes:
        rows: The joint path.
        claimed: The planner's own success, or None (the stock loop claims none).
        status: The planner's status.
        seconds: Wall-clock time of the call.
        repair: The repair the planner used.
        forced: ``res.screw_leaves_reach`` as ``(tau_from, tau_to, distance)``, or None.
        branch_exit: ``res.screw_branch_exit`` as ``(tau, joint name)``, or None.
    """

    rows: NDArray
    claimed: bool | None
    status: str
    seconds: float
    repair: str = "none"
    forced: tuple[float, float, float] | None = None
    branch_exit: tuple[float, str] | None = None


Runner = Callable[[Robot, NDArray, NDArray], Run]
"""A column: ``(robot, q_start, T_goal) -> Run``."""


def planner(method: str, solver: str, **options: object) -> Runner:
    """A column planning with :func:`sclerp_qp.plan` by ``method`` and ``solver``."""

    def run(robot: Robot, q_start: NDArray, T_goal: NDArray) -> Run:
        t0 = time.perf_counter()
        res = plan(robot, q_start, T_goal, method=method, solver=solver, **options)
        seconds = time.perf_counter() - t0
        f = res.screw_leaves_reach
        forced = None if f is None else (*f.tau_range, f.distance)
        e = res.screw_branch_exit
        exit_ = None if e is None else (e.tau, e.name)
        return Run(
            res.q, bool(res.success), str(res.status), seconds, str(res.repair), forced, exit_
        )

    return run


def stock_loop(robot: Robot, q_start: NDArray, T_goal: NDArray) -> Run:
    """The stock mink loop's column (:func:`~sclerp_qp.apps.bench.stock_mink.stock_mink_path`)."""
    path = stock_mink_path(robot, q_start, T_goal, solver="daqp")
    return Run(path.q, None, "qp_failed" if path.failed else "ran", path.seconds)


RUNNERS: dict[str, Runner] = {
    "pinv": planner("pinv", "daqp"),
    "qp (daqp)": planner("qp", "daqp"),
    "qp (row repairs)": planner("qp", "daqp", repairs=ROW_REPAIRS),
    "qp (osqp)": planner("qp", "osqp"),
    "mink loop": stock_loop,
}
