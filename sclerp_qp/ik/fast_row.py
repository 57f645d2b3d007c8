r"""mink's default row objective assembled by hand: FrameTask + DampingTask + PostureTask.

The same numbers as mink's ``FrameTask``, ``DampingTask`` and ``PostureTask`` objectives summed
(``tests/ik/test_row_qp.py`` checks the solution against ``mink.solve_ik`` to 1e-9), without
mink's per-task Python overhead, on the robot's dof columns only.

With the end-effector frame ``b`` at ``T_world_b`` and the target ``t`` at ``T_world_t``, mink's
frame-task error is the body-frame right-minus and its Jacobian

.. math::

    e = \log(T_{world,b}^{-1} T_{world,t}) = \log(T_{bt}), \qquad
    J = -J_{\log}(T_{tb})\, {}^bJ, \qquad T_{tb} = T_{world,t}^{-1} T_{world,b},

with twists ordered ``[v; ω]`` and ``{}^bJ = \mathrm{diag}(R^T, R^T) [J_p; J_r]`` the body
Jacobian of the site (MuJoCo's ``mj_jacSite`` is world-aligned at the site). With
``W = diag(w_pos I_3, w_ori I_3)`` the objective ``½ dq^T H dq + c^T dq`` is

.. math::

    H = (WJ)^T (WJ) + (\lambda + w_p) I, \qquad c = (WJ)^T (W e) - w_p\, dq_{ref},

the ``w_p`` terms only when a posture reference ``dq_ref`` is given (mink's ``PostureTask`` with
target ``q + dq_ref`` and cost ``sqrt(w_p)``; ``DampingTask`` with cost ``sqrt(λ)``).

The SE(3) operations are mink's own (its C extension, or its Python ``SE3`` where mink runs
without it, ``MINK_DISABLE_NATIVE``), so the two paths round alike.
"""

from __future__ import annotations

import os

import mujoco
import numpy as np
from mink.lie import SE3, SO3
from numpy.typing import NDArray

from .weights import QpWeights

try:
    if os.environ.get("MINK_DISABLE_NATIVE", ""):
        raise ImportError
    from mink.lie import _lie_ops_c as _native
except ImportError:  # pragma: no cover - mink built without its C extension
    _native = None


def wxyz_xyz(xmat: NDArray, xpos: NDArray) -> NDArray:
    """A pose as mink stores it, ``[w, x, y, z, p_x, p_y, p_z]``, from a rotation and a position."""
    if _native is not None:
        return _native.xmat_xpos_to_wxyz_xyz(xmat, xpos)
    rotation = SO3.from_matrix(np.asarray(xmat, dtype=float).reshape(3, 3))
    return SE3.from_rotation_and_translation(rotation, np.asarray(xpos, dtype=float)).wxyz_xyz


def frame_error_jacobian(
    target: NDArray, frame: NDArray, xmat: NDArray, jac_world: NDArray
) -> tuple[NDArray, NDArray]:
    """mink's ``FrameTask`` error (6,) and Jacobian (6 x k).

    Args:
        target: ``T_world_t`` as ``wxyz_xyz``.
        frame: ``T_world_b`` as ``wxyz_xyz``.
        xmat: ``R_world_b`` (9,), row-major, as MuJoCo stores it.
        jac_world: ``[J_p; J_r]`` (6 x k), world-aligned at the frame (``mj_jacSite``).
    """
    if _native is not None:
        error = _native.se3_rminus(target, frame)
        jlog = _native.se3_jlog(_native.se3_inverse_multiply(target, frame))
        adjoint = _native.se3_rotation_adjoint_from_xmat(xmat)
    else:
        error, jlog, adjoint = _python_ops(target, frame, xmat)
    return error, -(jlog @ (adjoint @ jac_world))


class FastRowObjective:
    """The default row objective (H, c) on the robot's dofs, from one MuJoCo data.

    Attributes:
        model: The MuJoCo model.
        data: The data the kinematics are computed in (shared with the caller's configuration).
        site_id: The end-effector site.
        dof: The robot's dof indices (Jacobian columns).
    """

    def __init__(
        self, model: mujoco.MjModel, data: mujoco.MjData, site_id: int, dof: NDArray
    ) -> None:
        self.model = model
        self.data = data
        self.site_id = int(site_id)
        self.dof = np.asarray(dof, dtype=np.intp)
        n = len(self.dof)
        self._jac = np.empty((6, model.nv))
        # Views into the buffers (of data, which outlives this object): cheaper than indexing.
        self._jacp, self._jacr = self._jac[:3], self._jac[3:]
        self._xmat = data.site_xmat[self.site_id]
        self._xpos = data.site_xpos[self.site_id]
        self._diag = slice(None, None, n + 1)
        self._all_dofs = n == model.nv and np.array_equal(self.dof, np.arange(n))
        self._weights: QpWeights | None = None
        self._w_column = self._w_negative = np.zeros(0)

    def objective(
        self, target: NDArray, weights: QpWeights, posture: NDArray | None
    ) -> tuple[NDArray, NDArray]:
        """``(H, c)`` at the data's current kinematics (``mj_kinematics`` and ``mj_comPos`` run).

        Args:
            target: ``T_world_ee`` target as ``wxyz_xyz``.
            weights: The QP weights.
            posture: The posture reference ``dq_ref`` (n,), or None.
        """
        mujoco.mj_jacSite(self.model, self.data, self._jacp, self._jacr, self.site_id)
        J = self._jac if self._all_dofs else self._jac[:, self.dof]
        xmat = self._xmat
        frame = wxyz_xyz(xmat, self._xpos)
        if _native is not None:
            error = _native.se3_rminus(target, frame)
            jlog = _native.se3_jlog(_native.se3_inverse_multiply(target, frame))
            adjoint = _native.se3_rotation_adjoint_from_xmat(xmat)
        else:
            error, jlog, adjoint = _python_ops(target, frame, xmat)
        if weights is not self._weights:
            self._weights = weights
            self._w_column = weights.task[:, None]
            self._w_negative = -weights.task
        # WJ = W (-jlog A J): the sign drops out of H and goes into c.
        WJ = ((self._w_column * jlog) @ adjoint) @ J
        H = WJ.T @ WJ
        c = (self._w_negative * error) @ WJ
        if posture is None:
            H.flat[self._diag] += weights.damping
        else:
            H.flat[self._diag] += weights.damping + weights.posture
            c -= weights.posture * posture
        return H, c


def _python_ops(target: NDArray, frame: NDArray, xmat: NDArray) -> tuple[NDArray, ...]:
    """mink's Python ``SE3`` for the error, ``jlog(T_tb)`` and ``diag(R^T, R^T)``."""
    T_t, T_b = SE3(wxyz_xyz=target), SE3(wxyz_xyz=frame)
    R = SO3.from_matrix(np.asarray(xmat, dtype=float).reshape(3, 3))
    return T_t.minus(T_b), (T_t.inverse() @ T_b).jlog(), SE3.from_rotation(R.inverse()).adjoint()
