"""Robustness of plan(): every plan ends, absurd inputs are refused, rows stay inside exactly."""

from __future__ import annotations

import threading

import numpy as np
import pytest

import sclerp_qp as sq
from sclerp_qp.ik.weights import QpWeights
from sclerp_qp.planning.context import MIN_JOINT_STEP
from sclerp_qp.planning.joint_line import joint_line
from sclerp_qp.planning.pinv import DIVERGENCE_STEP
from sclerp_qp.planning.tracker import MAX_SCREW_ROWS, screw_rows

Q_L = [0.3, -0.5, 0.2, 1.2, 0.1, 0.4, 0.0]


def _plan_guarded(*args, timeout: float = 300.0, **kwargs) -> sq.PlanResult:
    """``plan`` in a thread: a hang fails the test instead of stalling the run."""
    out: list = []
    worker = threading.Thread(target=lambda: out.append(sq.plan(*args, **kwargs)), daemon=True)
    worker.start()
    worker.join(timeout)
    assert not worker.is_alive(), "plan did not return"
    return out[0]


def _far_goal(x: float) -> np.ndarray:
    T = np.eye(4)
    T[0, 3] = x
    return T


@pytest.mark.filterwarnings("ignore::RuntimeWarning")
@pytest.mark.parametrize("x", [1e20, 1e155, 1e300])
def test_a_goal_absurdly_far_away_ends_with_a_status(baxter, x):
    res = _plan_guarded(baxter, np.zeros(7), _far_goal(x))
    assert res.status in (sq.Status.UNREACHABLE, sq.Status.MAX_ITERATIONS)
    assert not res.success
    assert np.all(np.isfinite(res.q))


@pytest.mark.filterwarnings("ignore::RuntimeWarning")
def test_screw_rows_are_capped_for_an_overflowing_distance():
    assert screw_rows(np.eye(4), _far_goal(1e155)) == MAX_SCREW_ROWS
    assert screw_rows(np.eye(4), _far_goal(1e300)) == MAX_SCREW_ROWS


def test_a_step_below_the_floor_is_refused_naming_max_step(baxter):
    with pytest.raises(sq.SclerpQPError, match=r"max_step = 1e-06 .* joint 's0'"):
        sq.plan(baxter, np.zeros(7), baxter.fk(Q_L), max_step=1e-6)


def test_velocity_limits_that_make_a_step_vanish_are_refused():
    arm = sq.Robot.from_screws(
        [[0, 0, 1], [0, 1, 0]],
        [[0, 0, 0], [0.3, 0, 0]],
        _far_goal(0.6),
        [-2, -2],
        [2, 2],
        velocity_limits=[1e-6, 1e6],  # the widest spread from_screws takes
    )
    with pytest.raises(sq.SclerpQPError, match=r"velocity_limits give joint 'j0' a step"):
        sq.plan(arm, [0.1, 0.1], arm.fk([0.5, 0.4]))
    assert MIN_JOINT_STEP > 0.0


def test_a_small_max_step_ends_within_the_budget(baxter):
    res = _plan_guarded(baxter, np.zeros(7), baxter.fk(Q_L), max_step=1e-5, max_iterations=500)
    assert res.status is sq.Status.MAX_ITERATIONS
    assert res.iterations <= 4 * 500
    assert "max_iterations = 500" in res.message


def test_max_iterations_counts_rows_reached_without_a_solve(baxter):
    # With loose tolerances every target 1 cm on is reached without a QP solve: they must count.
    loose = {"position_tolerance": 10.0, "orientation_tolerance": 10.0, "max_iterations": 50}
    res = _plan_guarded(baxter, np.zeros(7), _far_goal(1e3), repair=False, **loose)
    assert res.status is sq.Status.MAX_ITERATIONS
    assert len(res.q) == 51


def test_joint_lines_end_exactly_and_stay_between_their_ends():
    # a + (b - a) * (k / k) overshoots b by an ulp for these values
    a, b = np.array([-2.9008341868288254]), np.array([1.879621435201635])
    rows = joint_line(a, b, np.array([1.6]))
    assert len(rows) == 4
    assert rows[-1][0] == b[0]
    assert all(a[0] <= r[0] <= b[0] for r in rows)
    assert len(joint_line(a, b, np.array([1e-3]), max_rows=10)) == 11


def test_rows_lie_inside_the_limits_exactly(baxter):
    T = baxter.fk([1.32, -1.43, -2.29, 0.72, 0.53, 0.46, 1.89])
    T[:3, 3] = [-0.7, 0.18, 0.24]
    res = sq.plan(baxter, [-1.47, -1.05, -0.43, 2.53, 0.38, -0.62, -1.58], T)
    assert np.all(res.q >= baxter.lower) and np.all(res.q <= baxter.upper)
    assert res.max_limit_violation == 0.0


def test_pinv_far_goal_is_a_status_not_an_exception(baxter):
    res = sq.plan(baxter, np.zeros(7), _far_goal(1e10), method="pinv")
    assert res.status is sq.Status.DIVERGED
    assert "diverged" in res.message


def test_pinv_stops_where_a_row_would_jump(baxter):
    ur = sq.robots.ur5e()
    rng = np.random.default_rng(1)
    diverged = 0
    for _ in range(6):
        qs = rng.uniform(0.9 * ur.lower, 0.9 * ur.upper)
        qg = rng.uniform(0.9 * ur.lower, 0.9 * ur.upper)
        res = sq.plan(ur, qs, ur.fk(qg), method="pinv")
        assert res.max_joint_step <= DIVERGENCE_STEP
        if res.status is sq.Status.DIVERGED:
            diverged += 1
            assert "would move" in res.message and not res.success
    assert diverged >= 1


@pytest.mark.parametrize(
    ("option", "value"),
    [
        ("position_tolerance", "1e-4"),
        ("position_tolerance", [1e-4]),
        ("orientation_tolerance", True),
        ("max_step", complex(0.1, 0)),
        ("max_iterations", 1.5),
        ("max_iterations", float("nan")),
        ("max_iterations", 0),
        ("seed", -1),
        ("seed", 1.5),
        ("ik_samples", 2.5),
        ("weights", None),
        ("repair", "no"),
        ("repair", 0),
        ("clearance", "0.01"),
        ("solver", ["daqp"]),
        ("schedule", None),
    ],
)
def test_a_bad_option_is_refused_naming_it(baxter, option, value):
    with pytest.raises(sq.SclerpQPError, match=option):
        sq.plan(baxter, np.zeros(7), baxter.fk(Q_L), **{option: value})


@pytest.mark.parametrize(
    ("field", "value"),
    [
        ("position", float("nan")),
        ("orientation", float("inf")),
        ("damping", -1.0),
        ("posture", "1"),
    ],
)
def test_bad_qp_weights_are_refused_naming_the_field(field, value):
    with pytest.raises(sq.SclerpQPError, match=rf"QpWeights\.{field}"):
        QpWeights(**{field: value})


@pytest.mark.parametrize(
    "q_start",
    [
        [True, False, False, False, False, False, False],
        [0j, 0, 0, 0, 0, 0, 0],
        ["0.1", 0, 0, 0, 0, 0, 0],
        "0000000",
        [None, 0, 0, 0, 0, 0, 0],
    ],
)
def test_q_start_must_be_real_numbers(baxter, q_start):
    with pytest.raises(sq.InvalidConfigurationError, match="q_start must be numeric"):
        sq.plan(baxter, q_start, baxter.fk(Q_L))


def test_numpy_integers_and_floats_are_real_numbers(baxter):
    q = np.zeros(7, dtype=np.int64)
    res = sq.plan(baxter, q, baxter.fk(Q_L), max_iterations=np.int32(10_000), seed=np.int64(3))
    assert res.status is sq.Status.REACHED


@pytest.mark.parametrize("robot", [None, "baxter", 3])
def test_a_robot_that_is_not_one_is_refused(robot):
    with pytest.raises(sq.SclerpQPError, match=r"robot must be a sclerp_qp\.Robot"):
        sq.plan(robot, np.zeros(7), np.eye(4))


def test_a_goal_inside_an_obstacle_is_blocked_naming_it(baxter):
    T = baxter.fk(Q_L)
    ball = sq.Sphere(center=T[:3, 3], radius=0.05)
    res = sq.plan(baxter, np.zeros(7), T, obstacles=[ball])
    assert res.status is sq.Status.BLOCKED
    assert "the goal position itself is inside obstacle 'obstacle0' (50.0 mm deep)" in res.message


def test_a_goal_within_the_clearance_of_an_obstacle_is_blocked(baxter):
    T = baxter.fk(Q_L)
    ball = sq.Sphere(center=T[:3, 3] + [0.0, 0.0, 0.055], radius=0.05)
    res = sq.plan(baxter, np.zeros(7), T, obstacles=[ball], clearance=0.01)
    assert res.status is sq.Status.BLOCKED
    assert "itself is within the clearance 10.0 mm of obstacle 'obstacle0'" in res.message


@pytest.mark.parametrize("clearance", [-0.01, float("nan"), "0.01"])
def test_a_bad_clearance_is_refused_before_planning(baxter, clearance):
    ball = sq.Sphere(center=(0.0, 0.0, 2.0), radius=0.05)
    with pytest.raises(sq.SclerpQPError, match="clearance"):
        sq.plan(baxter, np.zeros(7), baxter.fk(Q_L), obstacles=[ball], clearance=clearance)


@pytest.mark.parametrize(
    ("make", "match"),
    [
        (lambda: sq.Sphere(center=(0, 0, 0), radius="0.1"), "Sphere radius must be a positive"),
        (lambda: sq.Sphere(center=(0, 0, 0), radius=True), "Sphere radius must be a positive"),
        (lambda: sq.Sphere(center=(1e300, 0, 0), radius=0.1), "Sphere center must lie within"),
        (lambda: sq.Capsule((0, 0, 0), (1, 0, 0), radius=1e300), "Capsule radius must be at most"),
    ],
)
def test_obstacles_with_strings_or_absurd_sizes_are_refused(make, match):
    with pytest.raises(sq.InvalidObstacleError, match=match):
        make()


@pytest.mark.parametrize("goals", [None, 3, "x", np.eye(4)])
def test_plan_sequence_needs_a_sequence_of_poses(baxter, goals):
    with pytest.raises(sq.SclerpQPError, match="goals must be a sequence of 4x4 poses"):
        sq.plan_sequence(baxter, np.zeros(7), goals)


@pytest.mark.parametrize(("option", "value"), [("tasks", None), ("limits", 3), ("tasks", "ab")])
def test_tasks_and_limits_must_be_sequences(baxter, option, value):
    with pytest.raises(sq.SclerpQPError, match=f"{option} must be a sequence of mink"):
        sq.plan(baxter, np.zeros(7), baxter.fk(Q_L), **{option: value})


@pytest.mark.parametrize(
    ("option", "value", "message"),
    [
        ("position_tolerance", 1e-300, r"position_tolerance must be at least 1e-10 m, got 1e-300"),
        ("orientation_tolerance", 1e-11, r"orientation_tolerance must be at least 1e-10 rad"),
        ("ik_samples", 100_000, r"ik_samples must be an integer in \[0, 1000\], got 100000"),
        ("max_iterations", 10**9, r"max_iterations must be an integer in \[1, 100000\]"),
    ],
)
def test_options_beyond_their_documented_bounds_are_refused_before_planning(
    baxter, option, value, message
):
    T_far = baxter.fk(np.zeros(7))
    T_far[:3, 3] += 5.0  # out of reach: planning it with these options would take minutes
    with pytest.raises(sq.InvalidInputError, match=message):
        sq.plan(baxter, np.zeros(7), T_far, **{option: value})


def test_the_smallest_tolerances_are_met_by_forward_kinematics(baxter):
    T = baxter.fk(Q_L)
    res = sq.plan(baxter, np.zeros(7), T, position_tolerance=1e-10, orientation_tolerance=1e-10)
    assert res.success
    reached = baxter.fk(res.q[-1])
    assert np.linalg.norm(reached[:3, 3] - T[:3, 3]) <= 1e-10


def test_a_path_that_reaches_a_goal_inside_an_obstacle_says_the_goal_is_inside(baxter):
    T = baxter.fk(Q_L)
    ball = sq.Sphere(center=T[:3, 3], radius=0.05)
    res = sq.plan(baxter, np.zeros(7), T, obstacles=[ball], method="pinv")  # through the ball
    assert res.status is sq.Status.BLOCKED and not res.success
    assert res.message.startswith("obstacle 'obstacle0' blocks the goal: the goal position itself")
    assert "blocks the path: from row" in res.message  # and where the path went into it
