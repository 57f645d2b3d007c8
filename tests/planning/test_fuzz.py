"""Property tests over plan's inputs: a result with honest rows or a SclerpQPError, nothing else."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import sclerp_qp as sq

BAXTER = sq.robots.baxter()
FUZZ = settings(
    max_examples=25, deadline=None, suppress_health_check=[HealthCheck.too_slow], database=None
)

floats = st.floats(allow_nan=True, allow_infinity=True, width=64)
odd = st.one_of(
    floats,
    st.integers(-(10**6), 10**6),
    st.integers(-(10**400), 10**400),  # beyond any float: refused by name, no OverflowError
    st.sampled_from([10**400, 1e-300, 1e300, np.float64(0.0), np.int64(7), 1000, 1001]),
    st.booleans(),
    st.none(),
    st.text(max_size=4),
    st.lists(st.floats(-1, 1), max_size=2),
)


def _check(res: sq.PlanResult, robot: sq.Robot, method: str) -> None:
    assert isinstance(res.status, sq.Status)
    assert np.all(np.isfinite(res.q))
    assert res.q.shape[1] == robot.n
    if method == "qp":
        assert np.all(res.q >= robot.lower) and np.all(res.q <= robot.upper)
    if res.success:
        assert res.status is sq.Status.REACHED
        assert res.final_position_error <= 1e-4 + 1e-12


def _plan(robot, q0, T, method="qp", **options):
    try:
        res = sq.plan(robot, q0, T, method=method, **options)
    except sq.SclerpQPError:
        return None
    _check(res, robot, method)
    return res


@pytest.mark.slow
@FUZZ
@given(
    q0=st.lists(st.floats(0.0, 1.0), min_size=7, max_size=7),
    goal=st.lists(st.floats(0.0, 1.0), min_size=7, max_size=7),
    shift=st.tuples(*(st.floats(-1e3, 1e3),) * 3),
    method=st.sampled_from(["qp", "pinv"]),
)
def test_plan_ends_with_honest_rows_for_any_goal(q0, goal, shift, method):
    lo, hi = BAXTER.lower, BAXTER.upper
    T = BAXTER.fk(lo + (hi - lo) * np.array(goal))
    T[:3, 3] += np.array(shift) * np.array([1e-3, 1.0, 1e-3])[np.arange(3) % 3]
    with np.errstate(all="ignore"):
        _plan(BAXTER, lo + (hi - lo) * np.array(q0), T, method, max_iterations=2000)


@pytest.mark.slow
@FUZZ
@given(
    option=st.sampled_from(
        [
            "position_tolerance",
            "orientation_tolerance",
            "max_step",
            "max_iterations",
            "beta",
            "repair",
            "ik_samples",
            "seed",
            "clearance",
            "solver",
            "schedule",
            "weights",
            "repairs",
        ]
    ),
    value=odd,
    method=st.sampled_from(["qp", "pinv"]),
)
def test_any_option_value_is_taken_or_refused_by_name(option, value, method):
    q0 = np.zeros(7)
    T = BAXTER.fk([0.3, -0.5, 0.2, 1.2, 0.1, 0.4, 0.0])
    try:
        res = sq.plan(BAXTER, q0, T, method=method, **{"max_iterations": 3000, option: value})
    except sq.SclerpQPError as exc:
        assert option.split("_")[0] in str(exc) or "repair" in str(exc)
        return
    _check(res, BAXTER, method)


@pytest.mark.slow
@FUZZ
@given(
    center=st.tuples(*(st.floats(-1.5, 1.5),) * 3),
    radius=st.floats(1e-3, 0.5),
    clearance=st.floats(0.0, 0.05),
)
def test_obstacles_anywhere_give_a_status(center, radius, clearance):
    T = BAXTER.fk([0.3, -0.5, 0.2, 1.2, 0.1, 0.4, 0.0])
    ball = sq.Sphere(center=center, radius=radius)
    res = _plan(BAXTER, np.zeros(7), T, obstacles=[ball], clearance=clearance)
    if res is not None and res.status is sq.Status.REACHED:
        assert res.min_clearance >= clearance - 1e-4


@pytest.mark.slow
@FUZZ
@given(
    n=st.integers(1, 5),
    data=st.data(),
)
def test_random_screw_arms_plan_or_refuse(n, data):
    unit = st.tuples(*(st.floats(-1, 1),) * 3).filter(lambda v: np.linalg.norm(v) > 1e-3)
    axes = [np.array(data.draw(unit)) for _ in range(n)]
    axes = [a / np.linalg.norm(a) for a in axes]
    points = [data.draw(st.tuples(*(st.floats(-1, 1),) * 3)) for _ in range(n)]
    lower = data.draw(st.lists(st.floats(-4, 0), min_size=n, max_size=n))
    upper = data.draw(st.lists(st.floats(0, 4), min_size=n, max_size=n))
    speeds = data.draw(st.lists(st.floats(1e-3, 1e3), min_size=n, max_size=n))
    types = data.draw(st.lists(st.sampled_from(["revolute", "prismatic"]), min_size=n, max_size=n))
    home = np.eye(4)
    home[:3, 3] = data.draw(st.tuples(*(st.floats(-1, 1),) * 3))
    try:
        arm = sq.Robot.from_screws(axes, points, home, lower, upper, types, None, speeds)
    except sq.SclerpQPError:
        return
    lo, hi = arm.lower, arm.upper
    s0 = np.array(data.draw(st.lists(st.floats(0, 1), min_size=n, max_size=n)))
    s1 = np.array(data.draw(st.lists(st.floats(0, 1), min_size=n, max_size=n)))
    method = data.draw(st.sampled_from(["qp", "pinv"]))
    _plan(arm, lo + (hi - lo) * s0, arm.fk(lo + (hi - lo) * s1), method, max_iterations=2000)


@FUZZ
@given(
    a=st.lists(st.floats(-1e6, 1e6), min_size=3, max_size=3),
    angle=st.floats(-10, 10),
    tau=st.one_of(st.floats(-2, 3), st.lists(st.floats(0, 1), min_size=1, max_size=5)),
)
def test_sclerp_returns_rigid_transforms_or_refuses(a, angle, tau):
    T = np.eye(4)
    T[:3, 3] = a
    c, s = np.cos(angle), np.sin(angle)
    T[:2, :2] = [[c, -s], [s, c]]
    try:
        out = sq.sclerp(np.eye(4), T, tau)
    except sq.SclerpQPError:
        return
    out = out.reshape(-1, 4, 4)
    assert np.all(np.isfinite(out))
    R = out[:, :3, :3]
    np.testing.assert_allclose(
        R @ np.swapaxes(R, 1, 2), np.broadcast_to(np.eye(3), R.shape), atol=1e-9
    )


@pytest.mark.parametrize("text", ["", "<mujoco>", "<mujoco><worldbody/></mujoco>", "<robot/>"])
def test_broken_mjcf_text_is_refused(text):
    with pytest.raises(sq.SclerpQPError):
        sq.Robot.from_mjcf(text or "<x/>", "ee")


HUGE = 10**400
SCENE_KEYS = ("radius", "center", "clearance")


@FUZZ
@given(
    where=st.sampled_from(["q_start", "goal", "radius", "center", "clearance"]),
    value=st.sampled_from([HUGE, -HUGE, 1e300, -1e300, 1e-300, float("nan")]),
)
def test_extreme_numbers_anywhere_give_a_result_or_a_sclerp_error(where, value):
    q0, T = np.zeros(7), BAXTER.fk([0.3, -0.5, 0.2, 1.2, 0.1, 0.4, 0.0])
    center, radius, clearance = [1.0, 1.0, 1.0], 0.05, 0.01
    if where == "q_start":
        q0 = [value, 0, 0, 0, 0, 0, 0]
    elif where == "goal":
        T = T.tolist()
        T[0][3] = value
    elif where == "radius":
        radius = value
    elif where == "center":
        center = [value, 0.0, 0.0]
    else:
        clearance = value
    try:
        ball = sq.Sphere(center=center, radius=radius)
    except sq.SclerpQPError:
        return
    scene = {"obstacles": [ball], "clearance": clearance} if where in SCENE_KEYS else {}
    with np.errstate(all="ignore"):  # no repair: a crash, not a path, is what this looks for
        _plan(BAXTER, q0, T, repair=False, max_iterations=500, **scene)
