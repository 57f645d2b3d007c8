"""The batched clearance against MuJoCo's mj_geomDistance, and its gradients."""

from __future__ import annotations

import mujoco
import numpy as np

from sclerp_qp.ik.collision import ObstacleAvoidance
from sclerp_qp.planning.cartesian.clearance import BatchClearance
from sclerp_qp.robot.poe import poe_chain


def _clearance(robot, problem):
    avoid = ObstacleAvoidance(robot, problem.obstacles, clearance=0.0)
    return avoid, BatchClearance(avoid, poe_chain(robot))


def test_distances_equal_mj_geom_distance_where_apart(torm_panda, one_cube):
    avoid, clear = _clearance(torm_panda, one_cube)
    rng = np.random.default_rng(0)
    Q = rng.uniform(torm_panda.lower, torm_panda.upper, (40, 7))
    D = clear.distances(Q)
    pairs = np.vstack([avoid.obstacle_pairs, avoid.self_pairs])
    m, d = avoid.model, avoid.data
    apart = overlapping = 0
    for i, q in enumerate(Q):
        d.qpos[torm_panda.qpos_adr] = q
        mujoco.mj_kinematics(m, d)
        for k, (a, b) in enumerate(pairs):
            exact = mujoco.mj_geomDistance(m, d, a, b, 10.0, None)
            if exact > 0.0:
                assert abs(D[i, k] - exact) < 1e-9
                apart += 1
            else:
                assert D[i, k] <= 1e-9  # overlapping pairs are negative (or touching)
                overlapping += 1
    assert apart > 100 and overlapping > 0


def test_far_pairs_get_a_lower_bound(torm_panda, one_cube):
    _, clear = _clearance(torm_panda, one_cube)
    Q = np.random.default_rng(1).uniform(torm_panda.lower, torm_panda.upper, (30, 7))
    exact, bounded = clear.distances(Q), clear.distances(Q, exact_below=0.05)
    near = exact < 0.05
    assert np.allclose(bounded[near], exact[near])
    assert np.all(bounded[~near] <= exact[~near] + 1e-12)
    assert np.all(bounded[~near] >= 0.05 - 1e-12)


def test_gradients_match_finite_differences(torm_panda, one_cube):
    _, clear = _clearance(torm_panda, one_cube)
    Q = np.random.default_rng(2).uniform(torm_panda.lower, torm_panda.upper, (30, 7))
    d, grad = clear.field(Q, active=0.1)
    h = 1e-6
    for j in range(7):
        up, down = Q.copy(), Q.copy()
        up[:, j] += h
        down[:, j] -= h
        fd = (clear.distances(up) - clear.distances(down)) / (2 * h)
        smooth = (d < 0.1) & (d > 1e-3)  # apart: the distance is differentiable
        assert np.abs(fd - grad[:, :, j])[smooth].max() < 1e-6
    assert np.all(grad[d >= 0.1] == 0.0)


def test_the_torm_panda_watches_jrls_self_pairs(torm_panda, one_cube):
    _, clear = _clearance(torm_panda, one_cube)
    pairs = {tuple(sorted(p)) for p in clear.self_names}
    base = {tuple(sorted(p)) for p in clear.obstacle_names if "link0_capsule" in p}
    # jrl's Panda: non-neighbours, less hand-link7, link5-link7 and its never-colliding pairs;
    # the fixed base's four pairs are watched as obstacle pairs
    assert len(pairs) == 12 and ("hand_capsule", "link6_capsule") in pairs
    assert ("link5_capsule", "link7_capsule") not in pairs
    assert {b for p in base for b in p} - {"link0_capsule"} == {
        "link5_capsule",
        "link6_capsule",
        "link7_capsule",
        "hand_capsule",
    }
