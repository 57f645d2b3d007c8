"""The stock mink loop over a path's waypoints, the baseline of bench cartesian."""

from __future__ import annotations

import numpy as np

import sclerp_qp as sq
from sclerp_qp.apps.bench.stock_mink import stock_mink_waypoints


def test_one_solve_a_waypoint_plus_settling_reaches_a_smooth_line():
    robot = sq.robots.panda()
    q0 = np.array([0.0, -0.3, 0.0, -2.0, 0.0, 1.8, 0.0])
    T0 = robot.fk(q0)
    poses = []
    for k in range(20):
        T = T0.copy()
        T[0, 3] += 0.004 * k
        poses.append(T)
    run = stock_mink_waypoints(robot, q0, poses)
    assert not run.failed and len(run.waypoint_index) == 20
    assert run.solves >= 20 and run.solves <= 20 * 4
    for i, T in zip(run.waypoint_index, poses, strict=True):
        assert np.linalg.norm(robot.fk(run.q[i])[:3, 3] - T[:3, 3]) <= 1e-4
