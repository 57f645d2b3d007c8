"""Tests for planning.planner: poses reached by FK, rows inside the limits, honest statuses."""

import itertools

import numpy as np
import pytest

import sclerp_qp as sq
from sclerp_qp import robots
from sclerp_qp.geometry.so3 import rotation_angle
from sclerp_qp.planning.evaluate import combined_screw_deviation

L = 0.069 + 0.36435 + 0.37429 + 0.229525
Z = 0.27035 - 0.069 - 0.010


def _pose(R, p):
    T = np.eye(4)
    T[:3, :3] = R
    T[:3, 3] = p
    return T


R_TWIST = np.array([[0.0, 0, -1], [0, 1, 0], [1, 0, 0]])
G_HANDLE = _pose(np.eye(3), [0.0, L - 0.3, Z])
G_TWIST = _pose(R_TWIST, [0.0, L - 0.3, Z])
G_OPEN = _pose(R_TWIST, [(L - 0.4) * np.cos(3 * np.pi / 8), (L - 0.4) * np.sin(3 * np.pi / 8), Z])
DOOR = [G_HANDLE, G_TWIST, G_OPEN]


def _fk_errors(robot, q, T_goal):
    T = robot.fk(q)
    return np.linalg.norm(T[:3, 3] - T_goal[:3, 3]), rotation_angle(T[:3, :3].T @ T_goal[:3, :3])


def _inside(robot, q):
    return bool(np.all(q >= robot.lower) and np.all(q <= robot.upper))


@pytest.fixture(scope="module")
def door_paths(baxter):
    return {m: sq.plan_sequence(baxter, np.zeros(7), DOOR, method=m) for m in sq.METHODS}


@pytest.mark.parametrize("method", ["qp", "pinv"])
def test_door_poses_reached_by_fk(baxter, door_paths, method):
    for res, T_goal in zip(door_paths[method], DOOR, strict=True):
        ep, ew = _fk_errors(baxter, res.q[-1], T_goal)
        assert ep <= 1e-4 and ew <= 1e-3
        np.testing.assert_allclose(res.final_position_error, ep, atol=1e-12)


def test_door_segments_chain(door_paths):
    for method in sq.METHODS:
        segs = door_paths[method]
        np.testing.assert_array_equal(segs[0].q[0], np.zeros(7))
        for a, b in itertools.pairwise(segs):
            np.testing.assert_array_equal(b.q[0], a.q[-1])


def test_qp_door_rows_inside_limits_and_pinv_breaks_e1(baxter, door_paths):
    for res in door_paths["qp"]:
        assert _inside(baxter, res.q)
        assert res.max_limit_violation == 0.0
        assert res.success and res.status is sq.Status.REACHED
        assert np.abs(np.diff(res.q, axis=0)).max() <= 0.1 + 1e-12
    first = door_paths["pinv"][0]
    e1 = baxter.names.index("e1")
    assert first.q[:, e1].min() < -1.0  # the seed's first move: e1 to about -1.69 (limit -0.05)
    assert first.status is sq.Status.JOINT_LIMITS_VIOLATED and not first.success
    assert first.violations[0].joint in baxter.names
    assert "e1" in {v.joint for v in first.violations}
    assert "e1" in first.message


def test_poses_are_fk_of_rows(baxter, door_paths):
    res = door_paths["qp"][1]
    for k in (0, len(res.q) // 2, -1):
        np.testing.assert_allclose(res.poses[k], baxter.fk(res.q[k]), atol=1e-12)


def _random_case(robot, rng, offset=0.5):
    span = robot.upper - robot.lower
    lo, hi = robot.lower + 0.05 * span, robot.upper - 0.05 * span
    q0 = rng.uniform(lo, hi)
    qg = np.clip(q0 + rng.uniform(-offset, offset, robot.n), lo, hi)
    return q0, robot.fk(qg)


@pytest.mark.parametrize("name", ["baxter", "panda", "scara", "ur5e"])
def test_random_local_moves_reached_inside_limits(name):
    robot = robots.get(name)
    rng = np.random.default_rng(7)
    for _ in range(4):
        q0, T_goal = _random_case(robot, rng)
        res = sq.plan(robot, q0, T_goal)
        ep, ew = _fk_errors(robot, res.q[-1], T_goal)
        assert res.success, res.message
        assert ep <= 1e-4 and ew <= 1e-3
        assert _inside(robot, res.q)
        np.testing.assert_array_equal(res.q[0], q0)
        if res.repair == "none":  # unrepaired rows lie on the screw within the tolerances
            assert res.max_deviation_position <= 1e-4 + 1e-12
            assert res.max_deviation_orientation <= 1e-3 + 1e-12


def test_global_move_is_repaired_inside_limits():
    robot = robots.panda()
    rng = np.random.default_rng(11)
    span = robot.upper - robot.lower
    lo, hi = robot.lower + 0.05 * span, robot.upper - 0.05 * span
    for _ in range(3):
        q0, qg = rng.uniform(lo, hi), rng.uniform(lo, hi)
        res = sq.plan(robot, q0, robot.fk(qg))
        ep, ew = _fk_errors(robot, res.q[-1], robot.fk(qg))
        assert res.success and ep <= 1e-4 and ew <= 1e-3
        assert _inside(robot, res.q)
        assert res.repair in set(sq.Repair)


def test_osqp_paths_stay_inside_limits(baxter):
    rng = np.random.default_rng(5)
    q0, T_goal = _random_case(baxter, rng, offset=0.3)
    res = sq.plan(baxter, q0, T_goal, solver="osqp")
    assert _inside(baxter, res.q)
    assert res.success, res.message


def test_goal_beyond_reach_is_unreachable_not_an_exception(baxter):
    T_goal = _pose(np.eye(3), [2.0, 2.0, 0.2])
    res = sq.plan(baxter, np.zeros(7), T_goal, ik_samples=2)
    assert res.status is sq.Status.UNREACHABLE
    assert not res.success
    assert res.final_position_error > 0.5
    assert _inside(baxter, res.q)
    assert "no configuration inside the limits" in res.message


def test_goal_reachable_only_outside_limits_is_reported():
    robot = robots.scara()
    quill = robot.names.index("quill")
    q_out = np.array([0.3, 0.4, 0.0, 0.2])
    q_out[quill] = robot.upper[quill] + 0.05
    res = sq.plan(robot, np.array([0.3, 0.4, 0.1, 0.2]), robot.fk(q_out), ik_samples=2)
    assert res.status is sq.Status.UNREACHABLE and not res.success
    assert "a configuration outside the limits reaches it" in res.message
    assert "IK starts" in res.message  # says what the claim rests on
    assert "quill" in res.message
    assert _inside(robot, res.q)


def test_repair_disabled_reports_stuck(baxter):
    res = sq.plan(baxter, np.zeros(7), G_HANDLE, repair=False)
    assert res.status is sq.Status.STUCK
    assert not res.success
    assert _inside(baxter, res.q)
    assert "blocked" in res.message


@pytest.mark.parametrize(
    ("kwargs", "error", "match"),
    [
        ({"q_start": np.zeros(6)}, sq.InvalidInputError, "7 entries"),
        ({"q_start": [np.nan] * 7}, sq.InvalidInputError, "NaN"),
        ({"q_start": [0, 0, 0, -0.2, 0, 0, 0]}, sq.InvalidConfigurationError, "'e1'.*by 0.15"),
        ({"T_goal": np.eye(3)}, sq.InvalidTransformError, "shape"),
        ({"T_goal": np.diag([1.0, 1, -1, 1])}, sq.InvalidTransformError, "det"),
        ({"method": "newton"}, sq.UnknownChoiceError, "pinv, qp"),
        ({"solver": "cplex"}, sq.UnknownChoiceError, "daqp"),
        ({"tolerance": 1.0}, sq.UnknownChoiceError, "position_tolerance"),
        ({"max_step": -1.0}, sq.InvalidInputError, "max_step"),
        ({"schedule": "fast"}, sq.UnknownChoiceError, "kinlib, seed"),
    ],
)
def test_bad_input_raises_value_error_naming_it(baxter, kwargs, error, match):
    args = {"q_start": np.zeros(7), "T_goal": G_HANDLE} | kwargs
    with pytest.raises(error, match=match):
        sq.plan(baxter, args.pop("q_start"), args.pop("T_goal"), **args)
    assert issubclass(error, ValueError)


def test_empty_sequence_is_refused(baxter):
    with pytest.raises(sq.InvalidInputError, match="at least one"):
        sq.plan_sequence(baxter, np.zeros(7), [])


def test_a_screw_through_a_wrist_singularity_is_repaired_by_lagging():
    robot = robots.ur5e()  # no redundancy: only the damped repair keeps close to the screw
    q0 = np.array([4.2236, -1.3457, 0.136, -4.2441, 2.6451, 4.5805])
    T_goal = robot.fk(np.array([4.1111, -1.3474, -0.1653, -4.5673, 2.4275, 4.5044]))
    blocked = sq.plan(robot, q0, T_goal, repair=False)
    assert blocked.status is sq.Status.STUCK and "blocked at tau" in blocked.message
    lagging = sq.plan(robot, q0, T_goal, repairs=("damped",))
    assert lagging.repair == "damped"
    assert lagging.max_deviation_position < 0.02  # the hand lags near the singularity only
    res = sq.plan(robot, q0, T_goal)  # every repair: the closest to the screw is kept
    ep, ew = _fk_errors(robot, res.q[-1], T_goal)
    assert res.success and ep <= 1e-4 and ew <= 1e-3
    assert _inside(robot, res.q)
    combined = combined_screw_deviation(res.poses, res.T_start, T_goal)
    assert combined <= combined_screw_deviation(lagging.poses, res.T_start, T_goal) + 1e-9


# --- max_deviation: a repair beyond the bound is not a success ----------------------------------


def _screw_deviation_by_fk(robot, res):
    from sclerp_qp.planning.evaluate import screw_deviation

    poses = np.stack([robot.fk(q) for q in res.q])
    return screw_deviation(poses, robot.fk(res.q[0]), res.T_goal)


@pytest.fixture(scope="module")
def blend_detour():
    """A Panda global move the limits block, repaired by blend alone: ~108 mm off the screw."""
    from sclerp_qp.apps.bench.plan import make_cases

    robot = robots.panda()
    case = make_cases(robot, "panda", "global", 1)[0]
    free = sq.plan(robot, case.q_start, case.T_goal, repairs=("blend",))
    return robot, case, free


def test_a_path_beyond_max_deviation_is_deviation_exceeded_with_the_path_kept(blend_detour):
    robot, case, free = blend_detour
    position, orientation = _screw_deviation_by_fk(robot, free)
    assert free.success and position > 0.05  # the bound below is far exceeded
    res = sq.plan(robot, case.q_start, case.T_goal, repairs=("blend",), max_deviation=(0.01, 0.1))
    assert res.status is sq.Status.DEVIATION_EXCEEDED and not res.success
    assert np.array_equal(res.q, free.q)  # the closest path found, not a truncated one
    ep, ew = _fk_errors(robot, res.q[-1], case.T_goal)
    assert ep <= 1e-4 and ew <= 1e-3 and _inside(robot, res.q)  # reached, inside the limits
    assert f"leaves the screw by {position * 1e3:.2f} mm and {orientation:.3f} rad" in res.message
    assert "beyond max_deviation = (10.00 mm, 0.100 rad)" in res.message
    assert "blend repair" in res.message


def test_a_path_within_max_deviation_is_reached(blend_detour):
    robot, case, free = blend_detour
    position, orientation = _screw_deviation_by_fk(robot, free)
    bound = (position + 1e-6, orientation + 1e-6)
    res = sq.plan(robot, case.q_start, case.T_goal, repairs=("blend",), max_deviation=bound)
    assert res.status is sq.Status.REACHED and res.success


def test_max_deviation_holds_on_every_segment_of_a_sequence_and_of_plan_many(blend_detour):
    robot, case, free = blend_detour
    goals = [case.T_goal, robot.fk(free.q[-1])]
    options = {"repairs": ("blend",), "max_deviation": (0.01, 0.1)}
    segments = sq.plan_sequence(robot, case.q_start, goals, **options)
    assert segments[0].status is sq.Status.DEVIATION_EXCEEDED
    assert np.array_equal(segments[1].q[0], segments[0].q[-1])
    for seg in segments:  # no segment is a success beyond the bound
        position, orientation = _screw_deviation_by_fk(robot, seg)
        assert seg.success == (position <= 0.01 and orientation <= 0.1 and seg.status == "reached")
    many = sq.plan_many(robot, [(case.q_start, case.T_goal)], backend="serial", **options)
    assert many[0].status is sq.Status.DEVIATION_EXCEEDED and np.array_equal(many[0].q, free.q)


def test_pinv_beyond_max_deviation_is_deviation_exceeded(baxter):
    q0 = np.array([0.3, -0.5, 0.2, 1.2, 0.1, 0.4, 0.0])
    T_goal = baxter.fk(q0 + 0.3)
    free = sq.plan(baxter, q0, T_goal, method="pinv")
    position, _ = _screw_deviation_by_fk(baxter, free)
    assert free.status is sq.Status.REACHED and position > 1e-4
    res = sq.plan(baxter, q0, T_goal, method="pinv", max_deviation=(1e-4, 1e-3))
    assert res.status is sq.Status.DEVIATION_EXCEEDED and not res.success
    assert "method pinv, no repair" in res.message
