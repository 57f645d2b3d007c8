"""``sclerp-qp path``'s outputs: a :class:`~sclerp_qp.PathResult` as the one move ``path`` of the
pipeline :mod:`~sclerp_qp.apps.pipeline` writes, and its waypoints' account for ``summary.json``.

The pipeline writes what ``plan`` writes for a move (the CSV of the rows, the figures, the timed
trajectory through every row, hence through the waypoints without stopping at each); the move's
figures of a :class:`~sclerp_qp.PlanResult` are the path's own, its "goal" the last waypoint.
"""

from __future__ import annotations

import math

import numpy as np

from ..planning.cartesian.result import PathResult
from ..planning.result import PlanResult, Repair

MOVE = "path"
"""The move name of a path's outputs: ``DIR/qp/path.csv``, ``path_timed.csv``."""


def as_move(result: PathResult) -> PlanResult:
    """The path as one move: its rows, status and message, its last waypoint as the goal, the
    final errors the last waypoint's, the deviation that of the rows between waypoints from
    their segments."""
    return PlanResult(
        q=result.q,
        poses=result.poses,
        T_start=result.poses[0],
        T_goal=result.waypoints[-1],
        method="qp",
        status=result.status,
        success=result.success,
        final_position_error=float(result.position_errors[-1]),
        final_orientation_error=float(result.orientation_errors[-1]),
        max_limit_violation=result.max_limit_violation,
        violations=result.violations,
        max_deviation_position=result.max_deviation_position,
        max_deviation_orientation=result.max_deviation_orientation,
        max_joint_step=result.max_joint_step,
        iterations=0,
        seconds=result.seconds,
        repair=Repair.NONE,
        message=result.message,
        min_clearance=result.min_clearance,
        closest_pair=result.closest_pair,
    )


def waypoint_summary(result: PathResult) -> dict[str, object]:
    """``summary.json``'s ``waypoints`` entry: each waypoint's row and errors, the steps between
    them, and the first failure."""
    failure = result.failure
    return {
        "count": len(result.waypoint_index),
        "row": result.waypoint_index.tolist(),
        "position_error": [float(e) for e in result.position_errors],
        "orientation_error": [float(e) for e in result.orientation_errors],
        "max_position_error": result.max_position_error,
        "max_orientation_error": result.max_orientation_error,
        "step": [float(s) for s in result.waypoint_steps],
        "mjac": result.mjac,
        "mjac_deg": math.degrees(result.mjac),
        "max_waypoint_step": result.max_waypoint_step,
        "min_self_clearance": result.min_self_clearance,
        "closest_self_pair": None
        if result.closest_self_pair is None
        else list(result.closest_self_pair),
        "failure": None
        if failure is None
        else {
            "waypoint": failure.waypoint,
            "reason": str(failure.reason),
            "message": failure.message,
            "reconfiguration": failure.reconfiguration,
            "joint": failure.joint,
        },
        "start_move": None if result.start is None else int(result.start.rows),
        "first_configuration": np.asarray(result.waypoint_q[0]).tolist(),
    }
