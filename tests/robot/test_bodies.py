"""Batched body and geom poses and point Jacobians against MuJoCo, on the chain and the tree."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest

import sclerp_qp as sq
from sclerp_qp.apps.scenes import scene_path
from sclerp_qp.apps.torm import torm_robot
from sclerp_qp.robot.bodies import BodyTree


@pytest.fixture(
    scope="module",
    params=["panda_capsules", "baxter_door", "scara"],
)
def robot(request) -> sq.Robot:
    if request.param == "panda_capsules":
        return torm_robot()
    if request.param == "baxter_door":
        return sq.Robot.from_mjcf(scene_path("baxter_door.xml"), ee_site="ee")
    return sq.robots.scara()


def test_body_geom_poses_and_point_jacobians_equal_mujocos(robot):
    rng = np.random.default_rng(0)
    Q = rng.uniform(robot.lower, robot.upper, (6, robot.n))
    m, d = robot.model, mujoco.MjData(robot.model)
    for tree in (BodyTree.of(robot), BodyTree(m, robot.names)):  # the chain's, the tree's
        R, p, axes, anchors = tree.kinematics(Q)
        geoms = np.arange(m.ngeom)
        G = tree.geom_poses(Q, geoms)
        body = np.full(1, m.nbody - 1)
        point = p[:, -1:] + np.array([0.01, -0.02, 0.03])
        J = tree.point_jacobians(point, body, axes, anchors)
        for k, q in enumerate(Q):
            d.qpos[:] = m.qpos0
            d.qpos[robot.qpos_adr] = q
            mujoco.mj_kinematics(m, d)
            mujoco.mj_comPos(m, d)
            assert np.allclose(R[k], d.xmat.reshape(-1, 3, 3), atol=1e-12)
            assert np.allclose(p[k], d.xpos, atol=1e-12)
            assert np.allclose(G.R[k], d.geom_xmat.reshape(-1, 3, 3), atol=1e-12)
            assert np.allclose(G.p[k], d.geom_xpos, atol=1e-12)
            jac = np.zeros((3, m.nv))
            mujoco.mj_jac(m, d, jac, None, point[k, 0], int(body[0]))
            assert np.allclose(J[k, 0], jac[:, robot.dof_adr], atol=1e-12)
