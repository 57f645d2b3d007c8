"""SE(3) helpers: the world-frame pose error and the end-effector point Jacobian.

Frames: ``T_world_ee`` is the end-effector pose in the base (world) frame. ``J_s`` is the spatial
Jacobian, whose columns are the joint screw axes ``[v; w]`` carried by the adjoint of the joints
before them, so ``V_s = J_s(q) dq`` is the spatial twist: ``v_s`` is the velocity of the body point
at the world origin. The *point* Jacobian of the end effector, ``v_ee = v_s + w x p_ee``, gives
position errors in metres at the hand.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from .so3 import hat, rotation_vector

ORIENTATION_WEIGHT = 0.1
"""Metres of distance one radian of orientation counts as (m/rad): a pose's combined distance is
``|dp| + ORIENTATION_WEIGHT * angle`` (m-equivalent), in the planner, its repairs and its IK."""


def combined_tolerance(position_tolerance: float, orientation_tolerance: float) -> float:
    """Twice the pose tolerances as one combined distance (m-eq): a path whose every row is within
    it of the screw is *on the screw* (no repair or report needed)."""
    return 2.0 * (position_tolerance + ORIENTATION_WEIGHT * orientation_tolerance)


def pose_error(T: NDArray, T_target: NDArray) -> NDArray:
    """The world-frame error ``[p_target - p; log(R_target R^T)]`` from ``T`` to ``T_target``."""
    e = np.empty(6)
    e[:3] = T_target[:3, 3] - T[:3, 3]
    e[3:] = rotation_vector(T_target[:3, :3] @ T[:3, :3].T)
    return e


def point_jacobian(T: NDArray, J_s: NDArray) -> NDArray:
    """The end-effector point Jacobian ``[J_v - [p] J_w; J_w]`` (world axes) from ``J_s``."""
    J = J_s.copy()
    J[:3] -= hat(T[:3, 3]) @ J_s[3:]
    return J
