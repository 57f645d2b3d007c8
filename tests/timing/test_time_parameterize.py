"""time_parameterize: limits by finite differences, rest at both ends, on the path, bad input."""

from __future__ import annotations

import dataclasses
from itertools import pairwise

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import sclerp_qp as sq
from sclerp_qp.timing.path import polyline_distance

DT = 1e-3
ARMS = tuple(sq.robots.BUNDLED)


def _local_plan(robot, seed: int = 0) -> sq.PlanResult:
    """A qp plan of a random local move inside the limits (as the benchmark's local set)."""
    rng = np.random.default_rng(seed)
    margin = 0.05 * (robot.upper - robot.lower)
    q0 = rng.uniform(robot.lower + margin, robot.upper - margin)
    q1 = np.clip(q0 + rng.uniform(-0.5, 0.5, robot.n), robot.lower + margin, robot.upper - margin)
    return sq.plan(robot, q0, robot.fk(q1), method="qp")


def _finite_differences(traj: sq.Trajectory, dt: float = DT):
    """Velocity and acceleration as a user checks them: 1 ms samples, finite differences."""
    t, q, _, _ = traj.sample(dt)
    uniform = q[: len(t) - 1] if t[-1] - t[-2] < dt * (1 - 1e-9) else q
    return q, np.diff(uniform, axis=0) / dt, np.diff(uniform, 2, axis=0) / dt**2


def _check_limits(traj: sq.Trajectory, robot, v_scale: float = 1.0, a_scale: float = 1.0):
    _, v, a = _finite_differences(traj)
    v_ratio = np.abs(v) / (v_scale * robot.velocity_limits)
    a_ratio = np.abs(a) / (a_scale * robot.acceleration_limits)
    assert v_ratio.max() <= 1.01, f"velocity {v_ratio.max():.4f} of the limit"
    assert a_ratio.max() <= 1.05, f"acceleration {a_ratio.max():.4f} of the limit"
    return v_ratio.max(), a_ratio.max()


@pytest.fixture(scope="module", params=ARMS)
def arm_plan(request):
    robot = sq.robots.get(request.param)
    return robot, _local_plan(robot, seed=ARMS.index(request.param))


@pytest.fixture(scope="module")
def baxter_sequence():
    robot = sq.robots.baxter()
    q0 = np.zeros(7)
    goals = [robot.fk(np.array(g)) for g in ([0.3, -0.4, 0.2, 1.0, 0.1, 0.4, 0.0],
                                             [0.0, -0.2, 0.0, 0.6, 0.0, 0.3, 0.2])]  # fmt: skip
    return robot, sq.plan_sequence(robot, q0, goals, method="qp")


def test_limits_hold_by_finite_differences_on_every_bundled_arm(arm_plan):
    robot, plan = arm_plan
    traj = sq.time_parameterize(robot, plan)
    v, a = _check_limits(traj, robot)
    # Time-optimal: some joint rides its velocity or its acceleration limit.
    assert max(v, a) > 0.95


def test_scales_shrink_the_limits_and_lengthen_the_motion(arm_plan):
    robot, plan = arm_plan
    full = sq.time_parameterize(robot, plan)
    slow = sq.time_parameterize(robot, plan, velocity_scale=0.5, acceleration_scale=0.25)
    _check_limits(slow, robot, 0.5, 0.25)
    np.testing.assert_allclose(slow.velocity_limits, 0.5 * robot.velocity_limits)
    np.testing.assert_allclose(slow.acceleration_limits, 0.25 * robot.acceleration_limits)
    assert slow.duration > 1.5 * full.duration


def test_starts_and_ends_at_rest_on_the_first_and_last_rows(arm_plan):
    robot, plan = arm_plan
    traj = sq.time_parameterize(robot, plan)
    t, q, qd, _ = traj.sample(0.01)
    assert t[0] == 0.0 and t[-1] == pytest.approx(traj.duration, abs=1e-12)
    np.testing.assert_allclose(q[0], plan.q[0], atol=1e-12)
    np.testing.assert_allclose(q[-1], plan.q[-1], atol=1e-12)
    np.testing.assert_allclose(qd[[0, -1]], 0.0, atol=1e-9)
    # At rest also by finite differences: the first and last millisecond barely move.
    _, v, _ = _finite_differences(traj)
    assert np.abs(v[[0, -1]]).max() < 0.01 * robot.velocity_limits.max()


def test_stays_on_the_polyline_of_rows_and_inside_the_joint_limits(arm_plan):
    robot, plan = arm_plan
    traj = sq.time_parameterize(robot, plan)
    q, _, _ = _finite_differences(traj)
    deviation = polyline_distance(q, plan.q)
    assert deviation.max() <= 2e-3 + 1e-9
    assert traj.max_path_deviation == pytest.approx(deviation.max(), abs=2e-4)
    assert np.all(q >= robot.lower - 1e-12) and np.all(q <= robot.upper + 1e-12)
    assert traj.warning == ""


def test_rows_are_timed_in_order_and_match_the_motion(arm_plan):
    robot, plan = arm_plan
    traj = sq.time_parameterize(robot, plan)
    assert traj.t.shape == (plan.rows,) and traj.q.shape == plan.q.shape
    assert traj.t[0] == 0.0 and traj.t[-1] == pytest.approx(traj.duration)
    assert np.all(np.diff(traj.t) >= 0.0)
    np.testing.assert_allclose(traj.q, plan.q, atol=2e-3)
    q, qd, _ = traj.at(traj.t)
    np.testing.assert_allclose(traj.q[1:-1], q[1:-1], atol=1e-12)
    np.testing.assert_allclose(traj.qd, qd, atol=1e-9)


def test_velocity_is_the_derivative_of_position(arm_plan):
    robot, plan = arm_plan
    traj = sq.time_parameterize(robot, plan)
    t = np.linspace(0.05, 0.95, 7) * traj.duration
    h = 1e-6
    q_plus = traj.at(t + h)[0]
    q_minus = traj.at(t - h)[0]
    np.testing.assert_allclose((q_plus - q_minus) / (2 * h), traj.at(t)[1], atol=1e-5)


def test_near_time_optimal_against_the_bang_bang_bound(arm_plan):
    robot, plan = arm_plan
    if plan.repair is sq.Repair.PATH:
        # The whole-path optimiser's rows wind (each step within the bound, the joints' speeds
        # not smoothed), which no timing of those rows can make near-optimal (README, Timing):
        # the 2x claim is for rows the tracker lays along the screw, so time those instead.
        rows_only = ("null_space", "damped", "blend", "joint_space")
        plan = sq.plan(robot, plan.q[0], plan.T_goal, repairs=rows_only)
    traj = sq.time_parameterize(robot, plan)
    bound = sq.bang_bang_time(plan.q, robot.velocity_limits, robot.acceleration_limits)
    assert traj.lower_bound == pytest.approx(bound)
    assert bound * (1 - 1e-3) <= traj.duration
    # Where the rows turn back the motion must stop to stay on them: the bound then holds for
    # each stop-to-stop part, and their sum bounds a motion that stops there.
    cuts = [0, *(int(np.searchsorted(traj.t, s)) for s in traj.stops), plan.rows - 1]
    vlim, alim = robot.velocity_limits, robot.acceleration_limits
    parts = sum(sq.bang_bang_time(plan.q[a : b + 1], vlim, alim) for a, b in pairwise(cuts))
    assert traj.duration <= 2.0 * parts
    if not traj.stops:
        assert traj.duration <= 2.0 * bound


def test_bang_bang_bound_by_hand():
    rows = np.array([[0.0, 0.0], [1.0, 0.1], [0.5, 0.2]])  # joint 0 travels 1.5, joint 1 0.2
    v, a = np.array([1.0, 1.0]), np.array([2.0, 2.0])
    # joint 0: 1.5 >= v²/a = 0.5, cruises: 1.5/1 + 1/2 = 2.0; joint 1: 2·sqrt(0.2/2) = 0.632
    assert sq.bang_bang_time(rows, v, a) == pytest.approx(2.0)


def test_a_sequence_keeps_the_limits_and_stops_only_where_it_turns_back(baxter_sequence):
    robot, plans = baxter_sequence
    traj = sq.time_parameterize(robot, plans)
    rows = np.vstack([plans[0].q, plans[1].q[1:]])
    assert traj.t.shape == (len(rows),)
    _check_limits(traj, robot)
    q, _, _ = _finite_differences(traj)
    assert polyline_distance(q, rows).max() <= 2e-3 + 1e-9
    np.testing.assert_allclose(q[[0, -1]], rows[[0, -1]], atol=1e-12)
    # The junction: the motion rests there exactly when the second move turns back.
    junction = plans[0].rows - 1
    back = float((rows[junction] - rows[junction - 1]) @ (rows[junction + 1] - rows[junction]))
    _, qd, _ = traj.at(traj.t[junction])
    if back < 0:
        assert traj.t[junction] in traj.stops or np.allclose(qd, 0.0, atol=1e-9)
    for stop in traj.stops:
        np.testing.assert_allclose(traj.at(stop)[1], 0.0, atol=1e-9)


def test_a_path_that_turns_back_stops_at_the_turn():
    robot = sq.robots.scara()
    out = np.linspace([0.0, 0.5, 0.05, 0.0], [0.8, 0.9, 0.15, 1.0], 20)
    rows = np.vstack([out, out[-2::-1]])  # there and back again
    traj = sq.time_parameterize(robot, rows)
    assert len(traj.stops) == 1
    t_turn = traj.t[len(out) - 1]
    assert traj.stops[0] == pytest.approx(t_turn)
    q, qd, _ = traj.at(t_turn)
    np.testing.assert_allclose(q[0], out[-1], atol=1e-12)
    np.testing.assert_allclose(qd, 0.0, atol=1e-9)
    _check_limits(traj, robot)


def _exact_ratios(traj: sq.Trajectory) -> tuple[float, float]:
    vmax, amax = traj.profile.extremes(33)
    return (vmax / traj.velocity_limits).max(), (amax / traj.acceleration_limits).max()


def test_the_check_catches_toppras_overshoot_between_gridpoints():
    """On a coarse grid toppra's solution exceeds a velocity limit inside a blend (it constrains
    gridpoints only); the check tightens that joint's limit and solves again."""
    from sclerp_qp.apps.door import seed_task
    from sclerp_qp.timing import parameterize as tp
    from sclerp_qp.timing.path import BlendedPath, simplify

    robot = sq.robots.baxter()
    plan = sq.plan(robot, np.zeros(7), seed_task().goals[0], method="pinv")
    path = BlendedPath(plan.q[simplify(plan.q, 1e-3)], 1e-3)
    grid = path.gridpoints(20)
    sd = tp._toppra(path, grid, robot.velocity_limits, robot.acceleration_limits)
    vmax, _ = tp._profile(path, grid, sd).extremes(33)
    assert (vmax / robot.velocity_limits).max() > 1.0 + 1e-5  # toppra alone: over the limit
    traj = sq.time_parameterize(robot, plan, intervals=20)
    assert traj.resolves >= 1
    v, a = _exact_ratios(traj)
    assert v <= 1.0 + 2e-6 and a <= 1.0 + 2e-6
    _check_limits(traj, robot)


@pytest.mark.parametrize("factor", [1.05, 1.3])
def test_an_overshooting_solution_is_resolved_or_slowed_down(monkeypatch, factor):
    """A toppra that answers too fast: 5% is tightened away, a persistent 30% slowed down."""
    from sclerp_qp.timing import parameterize as tp

    real = tp._toppra
    calls = []

    def too_fast(path, grid, vlim, alim):
        calls.append(1)
        sd = real(path, grid, vlim, alim)
        return sd * (factor if factor > 1.2 or len(calls) == 1 else 1.0)

    monkeypatch.setattr(tp, "_toppra", too_fast)
    robot = sq.robots.panda()
    traj = sq.time_parameterize(robot, _local_plan(robot, 3))
    assert len(calls) >= 2 and traj.resolves >= 1
    v, a = _exact_ratios(traj)
    assert v <= 1.0 + 2e-6 and a <= 1.0 + 2e-6
    _check_limits(traj, robot)


def test_rows_outside_the_limits_are_timed_with_a_warning():
    robot = sq.robots.baxter()
    rows = np.linspace(np.zeros(7), [0.3, -0.3, 0.2, -0.4, 0.1, 0.2, 0.0], 15)  # e1 < -0.05
    traj = sq.time_parameterize(robot, rows)
    assert traj.duration > 0.0
    assert "outside the joint limits" in traj.warning and "e1" in traj.warning


def test_a_pinv_plan_says_it_leaves_the_limits():
    robot = sq.robots.baxter()
    from sclerp_qp.apps.door import seed_task

    plan = sq.plan(robot, np.zeros(7), seed_task().goals[0], method="pinv")
    assert plan.max_limit_violation > 0
    assert "e1" in sq.time_parameterize(robot, plan).warning


def test_a_motionless_path_takes_no_time():
    robot = sq.robots.scara()
    traj = sq.time_parameterize(robot, np.tile([0.1, 0.2, 0.05, 0.0], (4, 1)))
    assert traj.duration == 0.0
    t, _, qd, _ = traj.sample(0.01)
    assert t.tolist() == [0.0] and np.all(qd == 0.0)


@pytest.mark.parametrize("scale", [0.0, -0.5, 1.5, float("nan"), "fast"])
def test_bad_scales_are_refused(scale):
    robot = sq.robots.scara()
    rows = np.linspace(np.zeros(4), [0.5, 0.5, 0.1, 0.5], 5)
    with pytest.raises(sq.SclerpQPError, match=r"velocity_scale must be in \[1e-06, 1\]"):
        sq.time_parameterize(robot, rows, velocity_scale=scale)
    with pytest.raises(sq.SclerpQPError, match=r"acceleration_scale must be in \[1e-06, 1\]"):
        sq.time_parameterize(robot, rows, acceleration_scale=scale)


@pytest.mark.parametrize(
    ("path", "message"),
    [
        (np.zeros((0, 4)), "the path is empty"),
        ([], "the path is empty"),
        (np.zeros((5, 7)), r"must be \(N, 4\) joint rows of this robot \(shoulder, elbow"),
        (np.zeros(4), r"must be \(N, 4\)"),
        (np.array([[0.0, 0.0, 0.0, 0.0], [0.1, np.nan, 0.0, 0.0]]), "row 1 .* non-finite elbow"),
        ("a path", "must be a PlanResult"),
    ],
)
def test_bad_paths_are_refused(path, message):
    with pytest.raises(sq.InvalidPathError, match=message):
        sq.time_parameterize(sq.robots.scara(), path)


def test_a_sequence_must_join_up(baxter_sequence):
    robot, plans = baxter_sequence
    moved = dataclasses.replace(plans[1], q=plans[1].q + 0.01)
    with pytest.raises(sq.InvalidPathError, match=r"move 2 starts 0\.01 away from where move 1"):
        sq.time_parameterize(robot, [plans[0], moved])


def test_sample_refuses_a_bad_step(arm_plan):
    robot, plan = arm_plan
    traj = sq.time_parameterize(robot, plan)
    for dt in (0.0, -1.0, float("nan"), "x"):
        with pytest.raises(sq.SclerpQPError, match="dt must be a positive number"):
            traj.sample(dt)
    t, *_ = traj.sample(0.3)
    assert t[-1] == pytest.approx(traj.duration) and np.all(np.diff(t) > 0)


def test_a_toppra_failure_is_a_timing_error(monkeypatch):
    import toppra.algorithm

    monkeypatch.setattr(
        toppra.algorithm.TOPPRA, "compute_parameterization", lambda *a, **k: (None, None, None)
    )
    rows = np.linspace(np.zeros(4), [0.5, 0.5, 0.1, 0.5], 5)
    with pytest.raises(sq.TimingError, match="toppra found no parameterisation"):
        sq.time_parameterize(sq.robots.scara(), rows)


HUGE = 10**400


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"path_tolerance": "x"}, "path_tolerance must be a positive number"),
        ({"path_tolerance": None}, "path_tolerance must be a positive number"),
        ({"path_tolerance": HUGE}, "path_tolerance must be a positive number"),
        ({"intervals": "x"}, r"intervals must be an integer in \[2, 20000\]"),
        ({"intervals": float("nan")}, r"intervals must be an integer in \[2, 20000\]"),
        ({"intervals": None}, r"intervals must be an integer in \[2, 20000\]"),
        ({"intervals": 2.5}, r"intervals must be an integer in \[2, 20000\], got 2\.5"),
        ({"intervals": 10**7}, r"intervals must be an integer in \[2, 20000\]"),
        ({"velocity_scale": "0.5"}, r"velocity_scale must be in \[1e-06, 1\]"),
        ({"velocity_scale": True}, r"velocity_scale must be in \[1e-06, 1\]"),
        ({"velocity_scale": HUGE}, r"velocity_scale must be in \[1e-06, 1\]"),
        ({"acceleration_scale": HUGE}, r"acceleration_scale must be in \[1e-06, 1\]"),
        ({"velocity_scale": 2.2e-313}, r"velocity_scale must be in \[1e-06, 1\]"),  # subnormal
    ],
)
def test_bad_arguments_are_refused_by_name(kwargs, message):
    rows = np.linspace(np.zeros(4), [0.5, 0.5, 0.1, 0.5], 5)
    with pytest.raises(sq.SclerpQPError, match=message):
        sq.time_parameterize(sq.robots.scara(), rows, **kwargs)


def test_a_robot_name_is_no_robot():
    with pytest.raises(
        sq.SclerpQPError, match=r"robot must be a sclerp_qp\.Robot .* to time a path, got str"
    ):
        sq.time_parameterize("baxter", np.zeros((2, 7)))


def test_a_row_beyond_any_joint_value_is_refused():
    rows = np.vstack([np.zeros(4), [1e300, 0.0, 0.0, 0.0]])
    with pytest.raises(sq.InvalidPathError, match=r"row 1 .* shoulder = 1e\+300, beyond"):
        sq.time_parameterize(sq.robots.scara(), rows)


@pytest.mark.parametrize("apart", [1e-13, 1e-11, 1e-9, 1e-7])
def test_two_rows_a_hair_apart_are_timed_at_their_bang_bang_bound(apart):
    robot = sq.robots.baxter()
    q0 = np.full(7, 0.2)
    step = apart * np.linspace(1.0, -0.5, 7)
    traj = sq.time_parameterize(robot, np.vstack([q0, q0 + step]))
    assert traj.duration > 0.0
    assert traj.duration == pytest.approx(traj.lower_bound, rel=1e-9)
    _, q, qd, qdd = traj.sample(traj.duration / 50)
    np.testing.assert_array_equal(q[[0, -1]], [q0, q0 + step])
    assert np.all(np.abs(qd) <= robot.velocity_limits * (1 + 1e-9))
    assert np.all(np.abs(qdd) <= robot.acceleration_limits * (1 + 1e-9))
    assert np.all(np.abs(q - q0) <= np.abs(step) + 1e-15)  # on the segment (to an ulp of q0)


def test_times_that_are_not_numbers_are_refused(arm_plan):
    robot, plan = arm_plan
    traj = sq.time_parameterize(robot, plan)
    for t in ("x", HUGE, [[0.1]], None):
        with pytest.raises(sq.SclerpQPError, match="t "):
            traj.at(t)


def test_sample_refuses_more_than_max_samples(arm_plan, monkeypatch):
    from sclerp_qp.timing import trajectory

    robot, plan = arm_plan
    traj = sq.time_parameterize(robot, plan)
    monkeypatch.setattr(trajectory, "MAX_SAMPLES", 1000)
    t, *_ = traj.sample(traj.duration / 990)
    assert len(t) <= 1000
    with pytest.raises(sq.SclerpQPError, match=r"at most 1000 samples: dt >= ") as info:
        traj.sample(traj.duration / 5000)
    smallest = float(str(info.value).split("dt >= ")[1].split(" s")[0])
    assert len(traj.sample(smallest * 1.001)[0]) <= 1000
    with pytest.raises(sq.SclerpQPError, match="dt must be a positive number"):
        traj.sample(HUGE)


def test_a_toppra_solution_that_stops_inside_the_path_names_where(monkeypatch):
    import toppra.algorithm

    real = toppra.algorithm.TOPPRA.compute_parameterization

    def stalled(self, *args, **kwargs):
        sdd, sd, v = real(self, *args, **kwargs)
        sd = sd.copy()
        sd[3] = 0.0
        return sdd, sd, v

    monkeypatch.setattr(toppra.algorithm.TOPPRA, "compute_parameterization", stalled)
    rows = np.linspace(np.zeros(4), [0.5, 0.5, 0.1, 0.5], 5)
    with pytest.raises(
        sq.TimingError, match=r"stops inside it: the path speed is 0 at gridpoint 3"
    ):
        sq.time_parameterize(sq.robots.scara(), rows)


_odd = st.one_of(
    st.floats(allow_nan=True, allow_infinity=True),
    st.integers(-(10**400), 10**400),
    st.booleans(),
    st.none(),
    st.text(max_size=3),
    st.sampled_from([0.5, 1, 64, "0.5", 2.5, np.float64(0.3), np.int64(100)]),
)


@settings(max_examples=60, deadline=None, database=None)
@given(
    name=st.sampled_from(["velocity_scale", "acceleration_scale", "path_tolerance", "intervals"]),
    value=_odd,
)
def test_any_argument_gives_a_trajectory_within_the_limits_or_a_sclerp_error(name, value):
    robot = sq.robots.scara()
    rows = np.linspace(np.zeros(4), [0.5, 0.5, 0.1, 0.5], 5)
    try:
        traj = sq.time_parameterize(robot, rows, **{name: value})
    except sq.SclerpQPError as exc:
        assert name in str(exc)
        return
    assert np.isfinite(traj.duration) and traj.duration >= traj.lower_bound * (1 - 1e-9)
    scale = float(value) if name.endswith("scale") else 1.0
    limits = {
        "velocity_scale": robot.velocity_limits,
        "acceleration_scale": robot.acceleration_limits,
    }
    for key, got in (("velocity_scale", traj.qd), ("acceleration_scale", traj.qdd)):
        bound = limits[key] * (scale if name == key else 1.0)
        assert np.all(np.abs(got) <= bound * (1 + 1e-6))
