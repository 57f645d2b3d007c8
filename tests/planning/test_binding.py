"""Tests of planning.binding: the clearance pair named where a plan stops, self pairs included."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest

import sclerp_qp as sq
from sclerp_qp.geometry.screw import ScrewMotion
from sclerp_qp.geometry.se3 import point_jacobian, pose_error
from sclerp_qp.ik.collision import ObstacleAvoidance
from sclerp_qp.planning.binding import LOOK_AHEAD, wanted_step

# A bundled-Panda start whose self pair joint1_geom / joint7_geom (upper arm and hand) lies at
# the distance the rows keep, 12 mm; turning joint 3 brings it nearer (see _self_case).
Q_SELF = np.array([2.370064, -1.294823, -2.372594, -2.743161, -0.104807, 0.498025, 1.562978])
PAIR = ("joint1_geom", "joint7_geom")


def _pair_distance(avoid: ObstacleAvoidance, q: np.ndarray, a: str, b: str) -> float:
    avoid._set(q)
    m = avoid.model
    return float(mujoco.mj_geomDistance(m, avoid.data, m.geom(a).id, m.geom(b).id, 10.0, None))


@pytest.fixture(scope="module")
def panda():
    return sq.robots.panda()


def _self_case(panda, turn):
    """Joint 3 turned by ``turn``: -0.01 brings the pair to 10.8 mm, -0.02 to 9.6 mm."""
    q_goal = Q_SELF.copy()
    q_goal[2] += turn
    far_box = sq.Box(panda.fk(Q_SELF)[:3, 3] + [0.0, 0.0, 0.4], (0.05, 0.05, 0.05), name="box")
    return panda.fk(q_goal), far_box


def test_a_self_pair_at_the_margin_is_named_not_the_box(panda):
    T_goal, box = _self_case(panda, -0.02)  # the goal itself needs the pair inside the clearance
    res = sq.plan(panda, Q_SELF, T_goal, obstacles=[box])
    assert res.status is sq.Status.BLOCKED and not res.success
    assert res.closest_pair == PAIR  # the binding pair, not the (far) box
    avoid = ObstacleAvoidance(panda, [box])
    d_last = _pair_distance(avoid, res.q[-1], *PAIR)
    assert abs(d_last - 0.012) < 1e-4  # held at clearance + margin
    assert min(avoid.distances(res.q[-1])).distance > 0.1  # the box is far away
    assert "robot geoms 'joint1_geom' and 'joint7_geom' (a self pair) block the path" in res.message
    assert f"they are {d_last * 1e3:.2f} mm apart" in res.message
    assert "clearance 10.0 mm + safety margin 2.0 mm = 12.0 mm (PlanOptions.safety_margin" in (
        res.message
    )
    assert "(obstacles)" not in res.message  # the old, wrong cause


@pytest.mark.parametrize("margin", [0.002, 0.0])
def test_a_near_path_into_the_margin_that_keeps_the_clearance_is_found(panda, margin):
    """Issue 22: a path within a hair of the screw that brings the pair to 10.8 mm, inside the
    rows' 12 mm, exists; a short step needs only a share of the margin."""
    T_goal, box = _self_case(panda, -0.01)
    res = sq.plan(panda, Q_SELF, T_goal, obstacles=[box], safety_margin=margin)
    assert res.success, res.message
    assert res.max_deviation_position < 1e-4 and res.max_deviation_orientation < 1e-3
    avoid = ObstacleAvoidance(panda, [box])
    closest = min(_pair_distance(avoid, q, *PAIR) for q in res.q)
    assert 0.01 - 1e-4 <= closest < 0.012  # into the margin, never inside the clearance


def test_an_obstacle_at_the_margin_is_named_with_the_margin_shown():
    """A box under Baxter's forearm, clearance + margin from the arm; the hand moves down."""
    robot = sq.robots.baxter()
    q0 = np.array([0.3, -0.5, 0.2, 1.2, 0.1, 0.4, 0.0])
    probe = ObstacleAvoidance(robot, [], self_collision=False)
    probe._set(q0)
    centre = probe.data.geom_xpos[probe.model.geom("w0_geom").id].copy()
    down = np.array([0.0, 0.0, -1.0])

    def box_at(depth: float) -> sq.Box:
        return sq.Box(centre + depth * down, (0.04, 0.04, 0.04), name="floor_box")

    near, far = 0.0, 0.2  # bisect the depth at which the arm's nearest geom is 12 mm above it
    for _ in range(40):
        mid = 0.5 * (near + far)
        gap = min(ObstacleAvoidance(robot, [box_at(mid)]).distances(q0)).distance
        near, far = (mid, far) if gap < 0.012 else (near, mid)
    box = box_at(far)
    assert abs(min(ObstacleAvoidance(robot, [box]).distances(q0)).distance - 0.012) < 1e-6
    T_goal = robot.fk(q0)
    T_goal[:3, 3] += 0.03 * down
    res = sq.plan(robot, q0, T_goal, obstacles=[box], repair=False)
    assert res.status is sq.Status.BLOCKED, res.message
    assert res.closest_pair is not None and res.closest_pair[1] == "floor_box"
    assert "obstacle 'floor_box' blocks the path" in res.message
    assert "safety margin 2.0 mm = 12.0 mm" in res.message
    assert res.min_clearance >= 0.01 - 1e-4


def test_the_wanted_step_heads_along_the_screw_inside_the_limits(panda):
    q = Q_SELF
    T_start = panda.fk(q)
    T_goal = panda.fk(q + 0.05)
    motion = ScrewMotion.between(T_start, T_goal)
    step = wanted_step(panda, q, motion)
    assert np.all(q + step >= panda.lower - 1e-12) and np.all(q + step <= panda.upper + 1e-12)
    T, J_s = panda.kinematics(q)
    e = pose_error(T, motion.at(LOOK_AHEAD))
    predicted = e - point_jacobian(T, J_s) @ step
    assert np.linalg.norm(predicted) < 1e-3 * np.linalg.norm(e)  # the step solves the linear task
