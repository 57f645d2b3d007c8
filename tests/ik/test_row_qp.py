"""Tests of sclerp_qp.ik.row_qp: RowQP against mink's own solve_ik, user tasks and limits."""

from __future__ import annotations

from pathlib import Path

import mink
import mujoco
import numpy as np
import pytest

import sclerp_qp as sq
from sclerp_qp.apps.obstacle_scene import obstacle_task, scene_file
from sclerp_qp.errors import InvalidInputError, UnknownChoiceError
from sclerp_qp.ik.collision import SAFETY_MARGIN, ObstacleAvoidance
from sclerp_qp.ik.collision_limit import CollisionLimit
from sclerp_qp.ik.fast_row import frame_error_jacobian, wxyz_xyz
from sclerp_qp.ik.row_qp import RowQP
from sclerp_qp.ik.weights import QpWeights

ARMS = ("baxter", "panda", "ur5e", "scara")
PRIMAL_TOL = 1e-12
"""DAQP's feasibility tolerance for mink's solve: its default, 1e-6, lets mink's box rows (general
rows there, simple bounds in RowQP) be violated by up to 1e-6."""
DOOR_SCENE = Path(__file__).resolve().parents[2] / "scenes" / "baxter_door.xml"


@pytest.fixture(scope="module", params=ARMS)
def arm(request) -> sq.Robot:
    return sq.robots.get(request.param)


@pytest.fixture(scope="module")
def door_robot() -> sq.Robot:
    return sq.Robot.from_mjcf(DOOR_SCENE, ee_site="ee")


class Reference:
    """mink's solve_ik on the default problem: FrameTask, DampingTask, PostureTask, limits."""

    def __init__(self, robot: sq.Robot) -> None:
        self.robot = robot
        self.configuration = mink.Configuration(robot.model)
        self.frame = mink.FrameTask(robot.ee_site, "site", 1.0, 1.0)
        self.damping = mink.DampingTask(robot.model, 1.0)
        self.posture = mink.PostureTask(robot.model, 1.0)
        self.joint_limit = mink.ConfigurationLimit(robot.model, gain=1.0)

    def solve(self, q, T_target, step, posture=None, weights=None, tasks=(), limits=()):
        """mink's v (robot dofs) and the velocity of every dof (nv,)."""
        robot = self.robot
        weights = QpWeights() if weights is None else weights
        self.configuration.update(robot.qpos(q))
        self.frame.set_target(mink.SE3.from_matrix(T_target))
        self.frame.set_position_cost(weights.position)
        self.frame.set_orientation_cost(weights.orientation)
        self.damping.set_cost(np.sqrt(weights.damping))
        all_tasks = [self.frame, self.damping, *tasks]
        if posture is not None:
            self.posture.set_target(robot.qpos(q + posture))
            self.posture.set_cost(np.sqrt(weights.posture))
            all_tasks.append(self.posture)
        speed = mink.VelocityLimit(robot.model, dict(zip(robot.names, step, strict=True)))
        v = mink.solve_ik(
            self.configuration,
            all_tasks,
            1.0,
            "daqp",
            damping=0.0,
            limits=[self.joint_limit, speed, *limits],
            primal_tol=PRIMAL_TOL,
        )
        return v[robot.dof_adr], v


def _box(robot, q, step):
    """The planner's box: mink's ConfigurationLimit (gain 1) and VelocityLimit, dt = 1."""
    return np.maximum(robot.lower - q, -step), np.minimum(robot.upper - q, step)


def _random_state(robot, rng):
    """q inside the limits (some joints close to one), a target near FK, a step, a posture."""
    q = rng.uniform(robot.lower, robot.upper)
    near = rng.random(robot.n) < 0.2
    edge = np.where(rng.random(robot.n) < 0.5, robot.lower, robot.upper)
    q[near] = (edge + (robot.lower + robot.upper - 2 * edge) * rng.uniform(0, 0.01, robot.n))[near]
    T_target = robot.fk(np.clip(q + rng.normal(0.0, 0.1, robot.n), robot.lower, robot.upper))
    step = rng.uniform(0.005, 0.3, robot.n)
    posture = rng.normal(0.0, 0.05, robot.n) if rng.random() < 0.5 else None
    weights = QpWeights(
        position=float(rng.uniform(0.3, 3.0)),
        orientation=float(rng.uniform(0.05, 1.0)),
        damping=float(10 ** rng.uniform(-6, -3)),
        posture=float(10 ** rng.uniform(-4, -1)),
    )
    return q, T_target, step, posture, weights


# --- the default problem is mink's ---------------------------------------------------------------


def test_fast_path_gives_mink_solve_ik_on_1000_random_states(arm):
    row, ref = RowQP(arm, QpWeights(), "daqp"), Reference(arm)
    rng = np.random.default_rng(7)
    worst, binding = 0.0, 0
    for _ in range(1000):
        q, T_target, step, posture, weights = _random_state(arm, rng)
        lo, hi = _box(arm, q, step)
        dq = row.solve(q, T_target, lo, hi, posture, weights)
        v, _ = ref.solve(q, T_target, step, posture, weights)
        worst = max(worst, float(np.abs(dq - v).max()))
        binding += bool(np.any(np.isclose(dq, lo, atol=1e-12) | np.isclose(dq, hi, atol=1e-12)))
    assert worst < 1e-9
    assert binding > 100  # the boxes bind on many states, not only the unconstrained optimum


def test_mink_objects_path_gives_the_same_numbers(arm):
    fast, slow = RowQP(arm), RowQP(arm, fast=False)
    ref = Reference(arm)
    rng = np.random.default_rng(8)
    for _ in range(50):
        q, T_target, step, posture, weights = _random_state(arm, rng)
        lo, hi = _box(arm, q, step)
        v, _ = ref.solve(q, T_target, step, posture, weights)
        np.testing.assert_allclose(slow.solve(q, T_target, lo, hi, posture, weights), v, atol=1e-9)
        np.testing.assert_allclose(fast.solve(q, T_target, lo, hi, posture, weights), v, atol=1e-9)


def _mink_error(robot, q, T_target):
    """mink's FrameTask error at q: ``log(T(q)^-1 T_target)``, twist ``[v; w]``."""
    cfg = robot.configuration(q)
    task = mink.FrameTask(robot.ee_site, "site", 1.0, 1.0)
    task.set_target(mink.SE3.from_matrix(T_target))
    return task.compute_error(cfg), task.compute_jacobian(cfg)[:, robot.dof_adr]


@pytest.mark.parametrize("name", ARMS)
def test_fast_error_and_jacobian_are_minks_and_match_finite_differences(name):
    robot = sq.robots.get(name)
    rng = np.random.default_rng(5)
    q = rng.uniform(robot.lower, robot.upper)
    T_target = robot.fk(np.clip(q + rng.normal(0, 0.2, robot.n), robot.lower, robot.upper))
    model, data = robot.model, mujoco.MjData(robot.model)
    data.qpos[:] = robot.qpos(q)
    mujoco.mj_kinematics(model, data)
    mujoco.mj_comPos(model, data)
    jac = np.empty((6, model.nv))
    mujoco.mj_jacSite(model, data, jac[:3], jac[3:], robot.site_id)
    xmat, xpos = data.site_xmat[robot.site_id], data.site_xpos[robot.site_id]
    target = wxyz_xyz(T_target[:3, :3].ravel(), T_target[:3, 3])
    error, J = frame_error_jacobian(target, wxyz_xyz(xmat, xpos), xmat, jac[:, robot.dof_adr])
    e_mink, J_mink = _mink_error(robot, q, T_target)
    np.testing.assert_allclose(error, e_mink, atol=1e-14)
    np.testing.assert_allclose(J, J_mink, atol=1e-13)
    h = 1e-6
    for j in range(robot.n):
        step = np.zeros(robot.n)
        step[j] = h
        fd = _mink_error(robot, q + step, T_target)[0] - _mink_error(robot, q - step, T_target)[0]
        np.testing.assert_allclose(fd / (2 * h), J[:, j], atol=1e-6)


def test_strided_and_integer_boxes_give_the_same_row():
    # DAQP reads raw buffers: a strided view or an int array must be converted, not misread.
    robot = sq.robots.panda()
    rng = np.random.default_rng(4)
    q, T_target, step, _, _ = _random_state(robot, rng)
    lo, hi = _box(robot, q, step)
    row = RowQP(robot)
    expected = row.solve(q, T_target, lo, hi)
    strided = np.stack([lo, hi], axis=1)
    np.testing.assert_array_equal(row.solve(q, T_target, strided[:, 0], strided[:, 1]), expected)
    ones = np.ones(robot.n, dtype=int)
    np.testing.assert_array_equal(
        row.solve(q, T_target, -ones, ones), row.solve(q, T_target, -ones * 1.0, ones * 1.0)
    )


def test_lists_are_accepted_and_an_empty_box_has_no_solution():
    robot = sq.robots.scara()
    q = np.array([0.3, 0.4, 0.1, 0.2])
    T_target = robot.fk(q + 0.05)
    row = RowQP(robot)
    box = (np.full(robot.n, -0.1), np.full(robot.n, 0.1))
    expected = row.solve(q, T_target, *box)
    got = row.solve(q.tolist(), T_target.tolist(), box[0].tolist(), box[1].tolist())
    np.testing.assert_array_equal(got, expected)
    assert row.solve(q, T_target, box[1], box[0]) is None  # lo > hi


def test_osqp_backend_agrees_with_daqp():
    robot = sq.robots.panda()
    rng = np.random.default_rng(3)
    q, T_target, step, posture, weights = _random_state(robot, rng)
    lo, hi = _box(robot, q, step)
    a = RowQP(robot, weights, "daqp").solve(q, T_target, lo, hi, posture)
    b = RowQP(robot, weights, "osqp").solve(q, T_target, lo, hi, posture)
    np.testing.assert_allclose(a, b, atol=1e-5)
    assert np.all(b >= lo) and np.all(b <= hi)


# --- user limits ---------------------------------------------------------------------------------


def _far_target(robot):
    q = np.clip(np.full(robot.n, 0.2), robot.lower, robot.upper)
    return q, robot.fk(np.clip(q + 0.4, robot.lower, robot.upper))


def test_user_velocity_limit_bounds_that_joint_to_001_a_row():
    robot = sq.robots.baxter()
    q, T_target = _far_target(robot)
    step = np.full(robot.n, 0.3)
    lo, hi = _box(robot, q, step)
    free = RowQP(robot).solve(q, T_target, lo, hi)
    assert abs(free[3]) > 0.05  # e1 would move far more than 0.01 rad
    slow = mink.VelocityLimit(robot.model, {"e1": 0.01})
    dq = RowQP(robot, limits=[slow]).solve(q, T_target, lo, hi)
    assert abs(dq[3]) <= 0.01 + 1e-12
    assert np.isclose(abs(dq[3]), 0.01)
    v, _ = Reference(robot).solve(q, T_target, step, limits=[slow])
    np.testing.assert_allclose(dq, v, atol=1e-9)


class HalfSpace(mink.Limit):
    """A user's limit: ``dq[joint] >= 0`` (the joint may only increase)."""

    def __init__(self, model, joint: str) -> None:
        self.nv = model.nv
        self.dof = int(model.jnt_dofadr[model.joint(joint).id])

    def compute_qp_inequalities(self, configuration, dt):
        G = np.zeros((1, self.nv))
        G[0, self.dof] = -1.0
        return mink.Constraint(G=G, h=np.zeros(1))


def test_user_written_limit_is_honoured():
    robot = sq.robots.panda()
    q, T_target = _far_target(robot)
    step = np.full(robot.n, 0.3)
    lo, hi = _box(robot, q, step)
    free = RowQP(robot).solve(q, T_target, lo, hi)
    joint = int(np.argmin(free))
    assert free[joint] < -1e-3
    limit = HalfSpace(robot.model, robot.names[joint])
    row = RowQP(robot, limits=[limit])
    dq = row.solve(q, T_target, lo, hi)
    assert dq[joint] >= -1e-12
    v, _ = Reference(robot).solve(q, T_target, step, limits=[limit])
    np.testing.assert_allclose(dq, v, atol=1e-9)
    G, h = row.inequalities(q)
    expected = np.zeros((1, robot.n))
    expected[0, joint] = -1.0
    np.testing.assert_array_equal(G, expected)
    np.testing.assert_array_equal(h, [0.0])


class WrongColumns(mink.Limit):
    def compute_qp_inequalities(self, configuration, dt):
        return mink.Constraint(G=np.zeros((1, configuration.nv + 1)), h=np.zeros(1))


def test_user_limit_with_wrong_shape_is_refused_before_the_solver():
    robot = sq.robots.panda()
    # refused when the row QP is built (ik/user_objects.py), before any solve
    with pytest.raises(InvalidInputError, match=r"limit WrongColumns returned G of shape \(1, 8\)"):
        RowQP(robot, limits=[WrongColumns()])


def test_inequalities_shapes(door_robot):
    robot = sq.robots.baxter()
    q = np.clip(np.zeros(robot.n), robot.lower, robot.upper)
    G, h = RowQP(robot).inequalities(q)
    assert G.shape == (0, robot.n) and h.shape == (0,)
    row = RowQP(robot, limits=[mink.VelocityLimit(robot.model, {"e1": 0.01, "w2": 0.02})])
    G, h = row.inequalities(q)
    assert G.shape == (4, robot.n) and h.shape == (4,)
    np.testing.assert_array_equal(np.abs(G).sum(axis=0), [0, 0, 0, 2, 0, 0, 2])
    np.testing.assert_allclose(h, [0.01, 0.02, 0.01, 0.02])
    # The door scene's ConfigurationLimit has rows of the door and knob hinges: left without a
    # robot column, their rows are dropped only if unbounded; columns are the robot's 7.
    limit = mink.ConfigurationLimit(door_robot.model, gain=1.0)
    G, h = RowQP(door_robot, limits=[limit]).inequalities(door_robot.q_home)
    assert door_robot.model.nv > door_robot.n
    assert G.shape[1] == door_robot.n and G.shape[0] == h.shape[0]
    robot_rows = np.abs(G).sum(axis=1) > 0
    assert robot_rows.sum() == 2 * door_robot.n


# --- user tasks ----------------------------------------------------------------------------------


def test_user_posture_task_changes_dq_of_a_redundant_arm():
    robot = sq.robots.baxter()
    q = np.array([0.3, -0.5, 0.2, 1.2, 0.1, 0.8, 0.0])
    T_target = robot.fk(q + 0.03)
    q_ref = q + np.array([0.0, 0.0, 0.8, 0.0, -0.8, 0.0, 0.0])  # roll the elbow over
    elbow = mink.PostureTask(robot.model, cost=0.1)
    elbow.set_target(robot.configuration(q_ref).q)
    step = np.full(robot.n, 0.3)
    lo, hi = _box(robot, q, step)
    plain = RowQP(robot).solve(q, T_target, lo, hi)
    steered = RowQP(robot, tasks=[elbow]).solve(q, T_target, lo, hi)
    assert np.abs(steered - plain).max() > 1e-3
    assert np.linalg.norm(q + steered - q_ref) < np.linalg.norm(q + plain - q_ref)
    v, _ = Reference(robot).solve(q, T_target, step, tasks=[elbow])
    np.testing.assert_allclose(steered, v, atol=1e-9)


class WrongTask(mink.PostureTask):
    def compute_qp_objective(self, configuration):
        return mink.Objective(np.eye(3), np.zeros(3))


def test_task_and_limit_types_and_shapes_are_checked():
    robot = sq.robots.panda()
    with pytest.raises(InvalidInputError, match=r"tasks\[0\] must be a mink task"):
        RowQP(robot, tasks=["posture"])
    with pytest.raises(InvalidInputError, match=r"limits\[1\] must be a mink limit"):
        RowQP(robot, limits=[HalfSpace(robot.model, "joint1"), (np.eye(7), np.ones(7))])
    with pytest.raises(UnknownChoiceError, match="valid choices"):
        RowQP(robot, solver="no-such-solver")
    with pytest.raises(InvalidInputError, match=r"QpWeights\.damping must be a finite number"):
        QpWeights(damping=-1.0)
    task = WrongTask(robot.model, 1.0)
    q = np.zeros(robot.n)
    with pytest.raises(InvalidInputError, match=r"task WrongTask returned H of shape \(3, 3\)"):
        RowQP(robot, tasks=[task]).solve(q, robot.fk(q), -np.ones(7), np.ones(7))
    with pytest.raises(InvalidInputError, match=r"lo must have shape \(7,\), got \(6,\)"):
        RowQP(robot).solve(q, robot.fk(q), -np.ones(6), np.ones(7))
    with pytest.raises(InvalidInputError, match="T_target must be 4x4"):
        RowQP(robot).solve(q, np.eye(3), -np.ones(7), np.ones(7))


# --- frozen joints -------------------------------------------------------------------------------


def test_door_scene_robot_solves_with_the_door_joints_frozen(door_robot):
    robot = door_robot
    assert {"door_hinge", "knob_hinge"} <= {
        robot.model.joint(j).name for j in range(robot.model.njnt)
    }
    assert robot.model.nv > robot.n
    row, ref = RowQP(robot), Reference(robot)
    user = RowQP(robot, limits=[mink.VelocityLimit(robot.model, {robot.names[0]: 0.3})])
    rng = np.random.default_rng(11)
    for _ in range(100):
        q, T_target, step, posture, weights = _random_state(robot, rng)
        lo, hi = _box(robot, q, step)
        dq = row.solve(q, T_target, lo, hi, posture, weights)
        v, v_all = ref.solve(q, T_target, step, posture, weights)
        frozen = np.setdiff1d(np.arange(robot.model.nv), robot.dof_adr)
        np.testing.assert_allclose(v_all[frozen], 0.0, atol=1e-12)
        np.testing.assert_allclose(dq, v, atol=1e-9)
        np.testing.assert_allclose(user.solve(q, T_target, lo, hi, posture, weights), v, atol=1e-9)


def test_frozen_joints_stay_at_qpos0_whoever_moved_the_shared_configuration(door_robot):
    robot = door_robot
    q = np.array([0.3, -0.5, 0.2, 1.2, 0.1, 0.8, 0.0])
    T_target = robot.fk(q + 0.05)
    row = RowQP(robot)
    box = (robot.lower - q, robot.upper - q)
    expected = row.solve(q, T_target, *box)
    door = robot.model.jnt_qposadr[robot.model.joint("door_hinge").id]
    opened = robot.qpos(q)
    opened[door] = 0.7
    row.configuration.update(opened)  # a user's mink code opens the door
    np.testing.assert_array_equal(row.solve(q, T_target, *box), expected)
    assert row.configuration.data.qpos[door] == robot.model.qpos0[door]


def test_door_scene_rows_reduce_the_pose_error(door_robot):
    robot = door_robot
    q = np.array([0.3, -0.5, 0.2, 1.2, 0.1, 0.8, 0.0])  # elbow bent, away from a singularity
    T_target = robot.fk(q + 0.1)
    row = RowQP(robot)
    for _ in range(5):  # Gauss-Newton on mink's error: quadratic convergence
        q = q + row.solve(q, T_target, robot.lower - q, robot.upper - q)
    err = mink.SE3.from_matrix(robot.fk(q)).minus(mink.SE3.from_matrix(T_target))
    assert np.linalg.norm(err) < 1e-10


def test_robot_configuration_holds_q_and_keeps_other_joints_at_qpos0(door_robot):
    robot = door_robot
    q = robot.clip(robot.q_home + 0.2)
    cfg = robot.configuration(q)
    np.testing.assert_array_equal(cfg.q[robot.qpos_adr], q)
    others = np.setdiff1d(np.arange(robot.model.nq), robot.qpos_adr)
    np.testing.assert_array_equal(cfg.q[others], robot.model.qpos0[others])
    T = cfg.get_transform_frame_to_world(robot.ee_site, "site").as_matrix()
    np.testing.assert_allclose(T, robot.fk(q), atol=1e-12)


# --- collision rows as a mink limit --------------------------------------------------------------


@pytest.fixture(scope="module")
def ball_scene():
    robot = sq.Robot.from_mjcf(scene_file(), "ee")
    task = obstacle_task(robot)
    path = sq.plan(robot, task.q_start, task.T_goal, "qp").q  # passes through the ball
    return robot, path


def test_collision_limit_equals_obstacle_avoidance_rows(ball_scene):
    robot, path = ball_scene
    avoid = ObstacleAvoidance(robot, ["ball"], clearance=0.01)
    limit = CollisionLimit(robot, avoid)
    row = RowQP(robot, limits=[limit])
    compared = 0
    for q in path:
        expected = avoid(q)
        got = limit.compute_qp_inequalities(robot.configuration(q), 1.0)
        G, h = row.inequalities(q)
        if expected is None:
            assert got.inactive and len(h) == 0
            continue
        compared += 1
        G_full = np.zeros((len(expected[1]), robot.model.nv))
        G_full[:, robot.dof_adr] = expected[0]
        np.testing.assert_array_equal(got.G, G_full)
        np.testing.assert_array_equal(got.h, expected[1])
        np.testing.assert_array_equal(G, expected[0])
        np.testing.assert_array_equal(h, expected[1])
    assert compared > 5


def test_collision_limit_of_another_robot_is_refused(ball_scene):
    robot, _ = ball_scene
    scara = sq.robots.scara()
    with pytest.raises(InvalidInputError, match="avoidance was built for the joints"):
        CollisionLimit(scara, ObstacleAvoidance(robot, ["ball"]))
    with pytest.raises(InvalidInputError, match=r"limits\[0\] is a CollisionLimit of another"):
        RowQP(sq.robots.baxter(), limits=[CollisionLimit.around(robot, ["ball"])])


def test_collision_limit_keeps_the_rows_in_a_solve(ball_scene):
    robot, path = ball_scene
    limit = CollisionLimit.around(robot, ["ball"], clearance=0.01)
    row, free = RowQP(robot, limits=[limit]), RowQP(robot)
    box = (np.full(robot.n, -0.1), np.full(robot.n, 0.1))
    binding = 0
    for q in path:
        rows = limit.rows(q)
        if rows is None or np.any(rows[1] < 0.0):  # only rows that dq = 0 satisfies
            continue
        G, h = rows
        dq = row.solve(q, robot.fk(path[-1]), *box)
        assert np.all(G @ dq <= h + 1e-9)
        binding += bool(np.any(G @ free.solve(q, robot.fk(path[-1]), *box) > h + 1e-6))
    assert binding > 0  # without the limit some of these rows would be crossed


def test_collision_limit_agrees_with_mink_where_both_see_the_pair_apart(ball_scene):
    robot, path = ball_scene
    avoid = ObstacleAvoidance(robot, ["ball"], clearance=0.01, self_collision=False)
    theirs = mink.CollisionAvoidanceLimit(
        robot.model,
        [(list(avoid.robot_geoms), ["ball"])],
        gain=avoid.gain,
        minimum_distance_from_collisions=avoid.clearance + SAFETY_MARGIN,
        collision_detection_distance=avoid.margin,
    )
    keep = avoid.clearance + SAFETY_MARGIN
    compared = 0
    for q in path:
        if min(d.distance for d in avoid.distances(q)) <= keep:
            continue
        ours = avoid(q)
        con = theirs.compute_qp_inequalities(robot.configuration(q), 1.0)
        bounded = np.isfinite(con.h)
        if ours is None:
            assert not bounded.any()
            continue
        G, h = ours
        Gm, hm = con.G[bounded][:, robot.dof_adr], con.h[bounded]
        assert G.shape == Gm.shape
        a, b = np.lexsort(G.T), np.lexsort(Gm.T)
        np.testing.assert_allclose(G[a], Gm[b], atol=1e-12)
        np.testing.assert_allclose(h[a], hm[b], atol=1e-12)
        compared += len(h)
    assert compared > 5


@pytest.mark.parametrize(
    ("field", "value"),
    [
        ("position", -0.1),
        ("orientation", float("nan")),
        ("damping", float("inf")),
        ("posture", "a"),
    ],
)
def test_qp_weights_refuse_bad_values_and_name_the_field(field, value):
    with pytest.raises(InvalidInputError, match=rf"QpWeights\.{field} must be a finite number"):
        QpWeights(**{field: value})
    assert QpWeights(**{field: np.float32(0.25)}).task.shape == (6,)
