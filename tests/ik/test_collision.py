"""Tests of sclerp_qp.obstacles and sclerp_qp.apps.obstacle_scene: primitives, rows, clearance."""

from __future__ import annotations

import json
import math

import mujoco
import numpy as np
import pytest

import sclerp_qp as sq
from sclerp_qp import robots
from sclerp_qp.apps.obstacle_scene import (
    Q_GOAL,
    Q_START,
    baxter_obstacle_mjcf,
    obstacle_task,
    scene_file,
)
from sclerp_qp.errors import InvalidInputError, InvalidObstacleError, UnknownChoiceError
from sclerp_qp.ik.collision import CLEARANCE_TOLERANCE, SAFETY_MARGIN, ObstacleAvoidance
from sclerp_qp.robot.obstacles import add_obstacles

CLEARANCE = 0.01
ROT_Z = np.array([[math.cos(0.7), -math.sin(0.7), 0], [math.sin(0.7), math.cos(0.7), 0], [0, 0, 1]])
"""A rotation by 0.7 rad about z."""


@pytest.fixture(scope="module")
def arm() -> sq.Robot:
    return robots.baxter()


@pytest.fixture(scope="module")
def scene_robot() -> sq.Robot:
    return sq.Robot.from_mjcf(scene_file(), "ee")


@pytest.fixture(scope="module")
def plans(scene_robot):
    """pinv and qp without obstacles, and qp avoiding the ball, in the obstacle scene."""
    task = obstacle_task(scene_robot)
    return {
        "pinv": sq.plan(scene_robot, task.q_start, task.T_goal, "pinv", obstacles=("ball",)),
        "free": sq.plan(scene_robot, task.q_start, task.T_goal, "qp"),
        "avoid": sq.plan(scene_robot, task.q_start, task.T_goal, "qp", obstacles=("ball",)),
    }


def _ball_clearance(robot: sq.Robot, rows: np.ndarray) -> np.ndarray:
    """Per row, the smallest mj_geomDistance between a robot link and the scene's ball."""
    model = robot.model
    data = mujoco.MjData(model)
    ball = model.geom("ball").id
    links = [g for g in range(model.ngeom) if model.geom(g).name.endswith("_geom")]
    out = []
    for q in rows:
        data.qpos[robot.qpos_adr] = q
        mujoco.mj_kinematics(model, data)
        out.append(min(mujoco.mj_geomDistance(model, data, g, ball, 10.0, None) for g in links))
    return np.array(out)


# --- primitives ----------------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("make", "words"),
    [
        (lambda: sq.Sphere((0, 0, 0), -0.1), "Sphere radius must be a positive"),
        (lambda: sq.Sphere((0, 0, 0), 0.0), "Sphere radius must be a positive"),
        (lambda: sq.Sphere((0, 0, 0), math.nan), "Sphere radius"),
        (lambda: sq.Sphere((0, math.nan, 0), 0.1), "Sphere center contains NaN"),
        (lambda: sq.Sphere((0, 0), 0.1), "Sphere center must have shape (3)"),
        (lambda: sq.Box((0, 0, 0), (0.1, -0.2, 0.1)), "the y half size is -0.2"),
        (lambda: sq.Box((0, 0, 0), (0.1, 0.2, 0.0)), "the z half size is 0.0"),
        (lambda: sq.Box((0, 0, 0), (0.1, 0.1, 0.1), np.diag([1, 1, -1])), "det"),
        (lambda: sq.Box((0, 0, 0), (0.1, 0.1, 0.1), np.eye(2)), "Box rotation must have shape"),
        (lambda: sq.Capsule((0, 0, 0), (0, 0, 1), -1.0), "Capsule radius"),
        (lambda: sq.Capsule((0, 0, 0), (0, 0, 0), 0.1), "p0 and p1 coincide"),
        (lambda: sq.Capsule((0, 0, 0), (0, 0, math.inf), 0.1), "Capsule p1 contains NaN or inf"),
    ],
)
def test_bad_primitive_raises_naming_the_problem(make, words):
    with pytest.raises(InvalidObstacleError, match=None) as info:
        make()
    assert isinstance(info.value, ValueError)
    assert words in str(info.value)


def test_primitives_are_frozen_and_hold_floats():
    s = sq.Sphere(np.array([0.1, 0.2, 0.3]), 1)
    assert s.center == (0.1, 0.2, 0.3) and s.radius == 1.0
    with pytest.raises(AttributeError):
        s.radius = 2.0  # type: ignore[misc]
    assert hash(s) == hash(sq.Sphere((0.1, 0.2, 0.3), 1.0))


def test_bad_obstacle_option_raises(arm):
    T = arm.fk(Q_GOAL)
    with pytest.raises(InvalidObstacleError, match=r"obstacles\[1\] must be a Sphere"):
        sq.plan(arm, Q_START, T, obstacles=[sq.Sphere((1, 1, 1), 0.1), {"r": 1}])
    with pytest.raises(InvalidObstacleError, match="two obstacles are named 'a'"):
        sq.plan(arm, Q_START, T, obstacles=[sq.Sphere((1, 1, 1), 0.1, "a")] * 2)
    with pytest.raises(InvalidInputError, match=r"clearance must be in \[0, 1000\] \(m\)"):
        sq.plan(arm, Q_START, T, obstacles=[sq.Sphere((1, 1, 1), 0.1)], clearance=-0.01)
    with pytest.raises(InvalidInputError, match=r"clearance must be in \[0, 1000\] \(m\)"):
        sq.plan(arm, Q_START, T, obstacles=[sq.Sphere((1, 1, 1), 0.1)], clearance=2000.0)


def test_unknown_scene_geom_lists_the_static_geoms(scene_robot):
    with pytest.raises(UnknownChoiceError, match="valid choices: ball, scene"):
        ObstacleAvoidance(scene_robot, ["table"])
    with pytest.raises(UnknownChoiceError):
        ObstacleAvoidance(scene_robot, ["w0_geom"])  # a robot geom is no obstacle


def test_obstacle_name_clashing_with_a_geom_is_refused(arm):
    with pytest.raises(InvalidObstacleError, match="'w0_geom' is already a geom"):
        ObstacleAvoidance(arm, [sq.Sphere((1, 1, 1), 0.1, "w0_geom")])


@pytest.mark.parametrize(
    "obstacle",
    [
        sq.Sphere((0.4, 0.5, 0.3), 0.07),
        sq.Box(
            (0.5, 0.3, 0.1),
            (0.05, 0.1, 0.02),
            ROT_Z,
        ),
        sq.Capsule((0.3, 0.6, -0.1), (0.5, 0.2, 0.4), 0.03),
    ],
)
def test_spec_geom_and_mjcf_attributes_agree(arm, obstacle):
    """The geom added to the planning model and the one written to MJCF are the same solid."""
    spec = arm.spec
    add_obstacles(spec, [obstacle])
    m_spec = spec.compile()
    xml = arm.to_mjcf().replace(
        "</worldbody>",
        "<geom name='x' "
        + " ".join(f"{k}='{v}'" for k, v in obstacle.mjcf().items())
        + " /></worldbody>",
    )
    m_xml = mujoco.MjModel.from_xml_string(xml)
    rng = np.random.default_rng(3)
    for q in rng.uniform(arm.lower, arm.upper, (5, arm.n)):
        dists = []
        for m, name in ((m_spec, "obstacle0"), (m_xml, "x")):
            d = mujoco.MjData(m)
            d.qpos[arm.qpos_adr] = q
            mujoco.mj_kinematics(m, d)
            dists.append(
                mujoco.mj_geomDistance(m, d, m.geom("w0_geom").id, m.geom(name).id, 9, None)
            )
        assert dists[0] == pytest.approx(dists[1], abs=1e-9)


# --- distances and rows --------------------------------------------------------------------------


def test_sphere_distance_matches_the_segment_formula(arm):
    """Capsule-sphere distance = |segment to centre| - r_capsule - r_sphere."""
    c = np.array([0.45, 0.35, 0.25])
    avoid = ObstacleAvoidance(arm, [sq.Sphere(c, 0.05)])
    q = np.array([0.2, -0.3, 0.1, 0.8, -0.2, 0.4, 0.3])
    got = {g.robot_geom: g.distance for g in avoid.distances(q)}
    m, d = avoid.model, avoid.data
    g = m.geom("w0_geom").id
    axis = d.geom_xmat[g].reshape(3, 3)[:, 2]
    a, b = d.geom_xpos[g] - m.geom_size[g, 1] * axis, d.geom_xpos[g] + m.geom_size[g, 1] * axis
    t = np.clip((c - a) @ (b - a) / ((b - a) @ (b - a)), 0.0, 1.0)
    expected = np.linalg.norm(a + t * (b - a) - c) - m.geom_size[g, 0] - 0.05
    assert got["w0_geom"] == pytest.approx(expected, abs=1e-9)


def test_rows_predict_the_distance_change(arm):
    """d(q + dq) - d(q) = -G dq to first order, for obstacle and self-collision rows."""
    q = np.array([0.3, -0.6, 0.2, 2.2, 0.1, 1.6, 0.0])  # wrist folded back near the upper arm
    m_probe = ObstacleAvoidance(arm, [])
    m_probe._set(q)
    c = m_probe.data.geom_xpos[m_probe.model.geom("e1_geom").id] + [0.0, 0.0, 0.1]
    avoid = ObstacleAvoidance(arm, [sq.Sphere(c, 0.04)], margin=0.3)
    G, h = avoid(q)
    assert G.shape[1] == arm.n and len(G) == len(h)
    rng = np.random.default_rng(0)
    eps = 1e-6
    pairs = [(a, b) for a, b in avoid._pairs]

    def near(qq):
        avoid._set(qq)
        out = [mujoco.mj_geomDistance(avoid.model, avoid.data, a, b, 0.3, None) for a, b in pairs]
        return np.array(out)

    d0 = near(q)
    active = d0 < 0.3
    assert active.sum() == len(G)
    assert np.allclose(h, avoid.gain * (d0[active] - avoid.clearance - avoid.safety))
    for _ in range(3):
        dq = rng.normal(size=arm.n)
        change = (near(q + eps * dq) - near(q - eps * dq))[active] / (2 * eps)
        assert np.allclose(change, -G @ dq, atol=1e-5)


def test_self_collision_skips_links_that_meet_at_a_joint(arm):
    avoid = ObstacleAvoidance(arm, [])
    names = {(avoid.model.geom(a).name, avoid.model.geom(b).name) for a, b in avoid._pairs}
    assert ("e0_geom", "w0_geom") not in names  # upper arm and forearm meet at the elbow
    assert ("s0_geom", "w2_geom") in names
    assert avoid(np.zeros(arm.n)) is None  # stretched out: nothing within the margin


def test_scene_file_equals_the_generator():
    assert scene_file().read_text() == baxter_obstacle_mjcf()


def test_unobstructed_paths_go_through_the_ball(scene_robot, plans):
    for name in ("pinv", "free"):
        clearance = _ball_clearance(scene_robot, plans[name].q)
        assert clearance.min() < -0.05, name  # deep inside the ball, not grazing it
        assert clearance[0] > 0.03 and clearance[-1] > 0.03  # start and goal are clear
    pinv = plans["pinv"]
    assert pinv.status is sq.Status.BLOCKED and not pinv.success
    assert pinv.min_clearance == pytest.approx(_ball_clearance(scene_robot, pinv.q).min())
    assert "obstacle 'ball' blocks the path" in pinv.message
    assert plans["free"].min_clearance is None


def test_avoiding_path_keeps_the_clearance_and_reaches(scene_robot, plans):
    res = plans["avoid"]
    assert res.success and res.status is sq.Status.REACHED, res.message
    clearance = _ball_clearance(scene_robot, res.q)
    assert clearance.min() >= CLEARANCE - CLEARANCE_TOLERANCE
    assert clearance.min() < CLEARANCE + SAFETY_MARGIN + 1e-3  # it had to go around
    assert res.min_clearance == pytest.approx(clearance.min(), abs=1e-12)
    assert res.closest_pair == ("w0_geom", "ball")  # the forearm, as in the unobstructed path
    assert res.max_deviation_position <= 2e-4  # the elbow went around, the hand stayed on the screw


def test_primitive_on_the_plain_arm_equals_the_scene_geom(arm, plans):
    task = obstacle_task(arm)
    res = sq.plan(arm, task.q_start, task.T_goal, obstacles=[task.obstacle])
    assert res.success
    assert np.allclose(res.q, plans["avoid"].q, atol=1e-9)
    assert res.closest_pair == plans["avoid"].closest_pair


def test_obstacle_covering_the_goal_is_blocked(arm):
    task = obstacle_task(arm)
    cover = sq.Sphere(task.T_goal[:3, 3], 0.05, name="cover")
    res = sq.plan(arm, task.q_start, task.T_goal, obstacles=[cover], ik_samples=2)
    assert res.status is sq.Status.BLOCKED and not res.success
    assert "obstacle 'cover'" in res.message and "row" in res.message
    assert res.closest_pair[1] == "cover"
    assert res.repair != "joint_space"  # the last resort would ignore the obstacle
    assert res.min_clearance >= 0.01 - 1e-4  # every row kept its clearance; it stopped short


def test_start_inside_an_obstacle_is_blocked_not_an_exception(arm):
    q0 = np.array(Q_START)
    inside = sq.Sphere(arm.fk(q0)[:3, 3], 0.05)
    res = sq.plan(arm, q0, arm.fk(Q_GOAL), obstacles=[inside], repair=False)
    assert res.status is sq.Status.BLOCKED and not res.success
    assert res.min_clearance < 0.0 and "from row 0" in res.message


# --- the benchmark -------------------------------------------------------------------------------


@pytest.mark.slow
def test_bench_quick_writes_its_table(tmp_path):
    from sclerp_qp.apps.bench import obstacles as bench

    bench.run(out_dir=tmp_path, quick=True)
    text = (tmp_path / "bench_obstacles.md").read_text()
    assert "| baxter | midpoint | qp, avoiding |" in text
    record = json.loads((tmp_path / "bench_obstacles.json").read_text())
    lines = {(s["arm"], s["set"], s["column"]): s for s in record["summary"]}
    for (arm, ball_set, column), s in lines.items():
        if column == "qp, avoiding":
            assert s["colliding"] == 0 and s["clearance_mm_min"] >= 9.9, (arm, ball_set)
        else:  # every ball sits on the unobstructed path
            assert s["colliding"] == s["cases"] and s["clearance_mm_min"] < 0.0, (arm, column)
    forearm = [s for (_, ball_set, _), s in lines.items() if ball_set == "forearm"]
    assert {s["arm"] for s in forearm} == {"baxter", "panda", "ur5e", "panda_capsules"}
    assert all(s["detours"] == 0 for s in forearm)  # a near path exists: no detour taken
    for case in record["cases"]:  # the record is enough to replay a case
        assert len(case["q_start"]) == len(case["q_goal"]) and case["obstacles"]


def test_door_leaf_of_the_door_scene_is_an_obstacle():
    """A scene geom on a body with its own joint (the leaf on door_hinge) is a static obstacle."""
    from sclerp_qp.apps.door import seed_task
    from sclerp_qp.apps.scenes import scene_path

    robot = sq.Robot.from_mjcf(scene_path("baxter_door.xml"), "ee")
    avoid = ObstacleAvoidance(robot, ["scene"])
    assert set(avoid.obstacle_names) == {"floor", "door_leaf", "knob_shaft", "knob_grip"}
    task = seed_task()
    res = sq.plan(robot, task.q_start, task.goals[0], obstacles=("door_leaf",), clearance=0.005)
    assert res.success and res.closest_pair == ("w2_geom", "door_leaf")
    assert res.min_clearance >= 0.005 - CLEARANCE_TOLERANCE


def test_example_writes_its_figures(tmp_path):
    import runpy
    from pathlib import Path

    path = Path(__file__).resolve().parents[2] / "examples" / "obstacle_avoidance.py"
    plans = runpy.run_path(str(path), run_name="example")["main"](str(tmp_path))
    assert plans["qp, avoiding"].success and plans["qp, no ball"].min_clearance is None
    assert (tmp_path / "paths.png").is_file() and (tmp_path / "clearance.png").is_file()


@pytest.mark.parametrize("clearance", [0.0, 0.1, 0.5])
def test_the_watched_distance_follows_the_clearance(clearance):
    """A pair gets a row once it is within the margin, which must exceed clearance + safety:
    a pair first seen inside the kept distance could not be kept out of it. The margin is the
    default watch distance or clearance + safety + 5 cm, so any clearance is accepted."""
    baxter = robots.baxter()
    q = np.array([0.3, -0.5, 0.2, 1.2, 0.1, 0.4, 0.0])
    ball = sq.Sphere(baxter.fk(q)[:3, 3] + [0.0, 0.0, 0.25], 0.05)
    avoid = ObstacleAvoidance(baxter, [ball], clearance=clearance, self_collision=False)
    assert avoid.margin >= clearance + SAFETY_MARGIN + 0.05 - 1e-12 and avoid.margin >= 0.1
    near = [d.distance for d in avoid.distances(q) if d.distance < avoid.margin]
    _, h = avoid(q)
    assert len(h) == len(near)  # every pair within the margin, and only those, has a row
    keep = clearance + SAFETY_MARGIN
    expected = sorted(0.5 * (d - keep) if d >= 0.0 else 0.0 for d in near)
    np.testing.assert_allclose(sorted(h), expected, atol=1e-12)


def test_a_clearance_of_a_tenth_plans():
    baxter = robots.baxter()
    q = np.array([0.3, -0.5, 0.2, 1.2, 0.1, 0.4, 0.0])
    far = sq.Sphere((1.0, -0.8, 1.0), 0.05)
    res = sq.plan(baxter, q, baxter.fk(q + 0.05), obstacles=[far], clearance=0.1)
    assert res.success and res.min_clearance >= 0.1


# --- clearance kept by every repair: no row closer than the clearance, or deeper than the start --


def test_sinking_row_finds_the_first_row_inside_the_clearance(scene_robot, plans):
    free = plans["free"].q  # through the ball
    avoid = ObstacleAvoidance(scene_robot, ["ball"], CLEARANCE)
    found = avoid.sinking_row(free)
    assert found is not None
    row, pair = found
    clearance = _ball_clearance(scene_robot, free)
    assert row == int(np.flatnonzero(clearance < CLEARANCE - CLEARANCE_TOLERANCE)[0])
    assert pair.obstacle == "ball" and pair.distance == pytest.approx(clearance[row], abs=1e-9)
    assert avoid.sinking_row(plans["avoid"].q) is None  # the avoiding path keeps it


def test_a_start_inside_may_stay_as_deep_but_not_sink_deeper(arm):
    q0 = np.array(Q_START)
    ball = sq.Sphere(arm.fk(q0)[:3, 3] + [0.02, 0.0, 0.0], 0.05)  # the hand inside, off-centre
    avoid = ObstacleAvoidance(arm, [ball], CLEARANCE)
    depth = min(avoid.distances(q0)).distance
    assert depth < 0.0
    assert avoid.sinking_row([q0, q0, q0]) is None  # as deep as the start: allowed
    moves = [q0 + step for step in 0.05 * np.vstack([np.eye(arm.n), -np.eye(arm.n)])]
    deeper = min(moves, key=lambda q: min(avoid.distances(q)).distance)
    assert min(avoid.distances(deeper)).distance < depth - 1e-3
    row, pair = avoid.sinking_row([q0, q0, deeper])
    assert row == 2 and pair.distance < depth


def _box_under_the_forearm(robot, q0, gap=0.012):
    """A box whose top is ``gap`` below the nearest geom of Baxter's arm at ``q0``."""
    probe = ObstacleAvoidance(robot, [], self_collision=False)
    probe._set(q0)
    centre = probe.data.geom_xpos[probe.model.geom("w0_geom").id].copy()
    near, far = 0.0, 0.2
    for _ in range(40):
        mid = 0.5 * (near + far)
        box = sq.Box(centre - [0.0, 0.0, mid], (0.04, 0.04, 0.04), name="floor_box")
        d = min(ObstacleAvoidance(robot, [box]).distances(q0)).distance
        near, far = (mid, far) if d < gap else (near, mid)
    return sq.Box(centre - [0.0, 0.0, far], (0.04, 0.04, 0.04), name="floor_box")


def test_a_repair_whose_path_sinks_is_refused_and_a_sequence_starts_clear(arm, monkeypatch):
    from sclerp_qp.ik.multistart import pose_ik
    from sclerp_qp.planning import planner
    from sclerp_qp.planning.repairs import Candidate

    q0 = np.array([0.3, -0.5, 0.2, 1.2, 0.1, 0.4, 0.0])
    box = _box_under_the_forearm(arm, q0)
    T_goal = arm.fk(q0)
    T_goal[:3, 3] += [0.0, 0.0, -0.03]
    q_goal = pose_ik(arm, T_goal, q0).q
    avoid = ObstacleAvoidance(arm, [box], CLEARANCE)
    straight = [q0 + s * (q_goal - q0) for s in np.linspace(0.0, 1.0, 20)]
    assert avoid.sinking_row(straight) is not None  # the joint line dips into the box

    class Sinking:  # a repair that returns that line as reached
        kind, fallback, refines = sq.Repair.BLEND, False, False

        def run(self, problem):
            return Candidate(list(straight), self.kind, 0, True)

    monkeypatch.setattr(planner, "REPAIRS", {"blend": Sinking()})
    segments = sq.plan_sequence(arm, q0, [T_goal, arm.fk(q0)], obstacles=[box], repairs=("blend",))
    first = segments[0]
    assert first.status is sq.Status.BLOCKED and not first.success
    assert "refused the blend repair's path" in first.message and "'floor_box'" in first.message
    for seg in segments:
        assert avoid.sinking_row(seg.q) is None
    assert min(avoid.distances(segments[1].q[0])).distance >= CLEARANCE - CLEARANCE_TOLERANCE


def test_whatever_the_planner_returns_the_result_stops_before_a_sinking_row(arm, monkeypatch):
    from sclerp_qp.planning import planner
    from sclerp_qp.planning.context import Draft

    task = obstacle_task(arm)
    through = sq.plan(arm, task.q_start, task.T_goal).q  # the free path, through the ball
    monkeypatch.setattr(planner, "_plan_qp", lambda ctx, q0, T: Draft(list(through), 1))
    res = sq.plan(arm, task.q_start, task.T_goal, obstacles=[task.obstacle])
    avoid = ObstacleAvoidance(arm, [task.obstacle], CLEARANCE)
    row, pair = avoid.sinking_row(through)
    assert res.status is sq.Status.BLOCKED and res.rows == row
    assert np.array_equal(res.q, through[:row])
    assert f"the path stops before row {row}" in res.message and pair.robot_geom in res.message
    assert avoid.sinking_row(res.q) is None


def test_the_rows_keep_the_share_of_the_margin_their_step_needs(arm):
    from sclerp_qp.ik.collision import margin_scale

    q = np.array([0.3, -0.5, 0.2, 1.2, 0.1, 0.4, 0.0])
    ball = sq.Sphere(arm.fk(q)[:3, 3] + [0.0, 0.0, 0.2], 0.05)
    avoid = ObstacleAvoidance(arm, [ball], CLEARANCE, self_collision=False)
    near = sorted(d.distance for d in avoid.distances(q) if d.distance < avoid.margin)
    assert near and min(near) > 0.0  # apart, some within the watch distance
    for scale in (1.0, 0.25, 0.0):
        _, h = avoid(q, scale)
        keep = CLEARANCE + SAFETY_MARGIN * scale
        np.testing.assert_allclose(sorted(h), sorted(0.5 * (d - keep) for d in near), atol=1e-12)
    step = np.full(arm.n, 0.1)
    assert margin_scale(np.zeros(arm.n), step) == 0.0
    assert margin_scale(0.05 * np.eye(arm.n)[2], step) == pytest.approx(0.25)
    assert margin_scale(np.full(arm.n, 0.3), step) == 1.0  # at most the full margin
