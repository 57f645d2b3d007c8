"""One Robot shared by several threads plans exactly what it plans serially."""

from __future__ import annotations

from concurrent.futures import ThreadPoolExecutor

import numpy as np
import pytest

import sclerp_qp as sq


def _cases(robot: sq.Robot, count: int, seed: int) -> list[tuple[np.ndarray, np.ndarray]]:
    rng = np.random.default_rng(seed)
    lo, hi = robot.lower, robot.upper
    margin = 0.05 * (hi - lo)
    out = []
    for _ in range(count):
        q0 = rng.uniform(lo + margin, hi - margin)
        q1 = np.clip(q0 + rng.uniform(-0.5, 0.5, robot.n), lo + margin, hi - margin)
        out.append((q0, robot.fk(q1)))
    return out


@pytest.mark.parametrize("method", ["qp", pytest.param("pinv", marks=pytest.mark.slow)])
def test_threads_planning_on_one_robot_give_the_serial_results(method):
    robot = sq.robots.baxter()
    cases = _cases(robot, 16, seed=7)
    serial = [sq.plan(robot, q0, T, method=method) for q0, T in cases]
    with ThreadPoolExecutor(max_workers=4) as pool:
        futures = [pool.submit(sq.plan, robot, q0, T, method=method) for q0, T in cases * 2]
        threaded = [f.result(timeout=600) for f in futures]
    for i, res in enumerate(threaded):
        ref = serial[i % len(cases)]
        np.testing.assert_array_equal(res.q, ref.q)
        assert res.status is ref.status and res.success == ref.success
        poses = np.array([robot.fk(q) for q in res.q])
        np.testing.assert_allclose(res.poses, poses, atol=1e-12)


def test_threads_with_obstacles_give_the_serial_results():
    robot = sq.robots.baxter()
    cases = _cases(robot, 6, seed=3)
    ball = sq.Sphere(center=(0.5, 0.5, 0.5), radius=0.1)
    serial = [sq.plan(robot, q0, T, obstacles=[ball]) for q0, T in cases]
    with ThreadPoolExecutor(max_workers=3) as pool:
        futures = [pool.submit(sq.plan, robot, q0, T, obstacles=[ball]) for q0, T in cases * 2]
        threaded = [f.result(timeout=600) for f in futures]
    for i, res in enumerate(threaded):
        ref = serial[i % len(cases)]
        np.testing.assert_array_equal(res.q, ref.q)
        assert res.min_clearance == ref.min_clearance


def test_each_thread_has_its_own_data():
    robot = sq.robots.baxter()
    with ThreadPoolExecutor(max_workers=1) as pool:
        other = pool.submit(lambda: robot.data).result()
    assert other is not robot.data
    assert robot.data is robot.data
