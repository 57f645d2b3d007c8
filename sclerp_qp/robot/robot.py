"""A serial robot arm: a MuJoCo model, an end-effector site, and the arm's joints in it.

:class:`Robot` is the one robot type of the package. It is built either from the seed's screw
description (:meth:`Robot.from_screws`: joint axes, points on the axes, home pose) or from any
MuJoCo model (:meth:`Robot.from_mjcf`, :meth:`Robot.from_spec`). Kinematics always come from
MuJoCo, so that mink solves on exactly the same model.

Frames and conventions (docs/design.md): ``T_world_ee`` is the pose of the end-effector site in the
world frame. The spatial Jacobian ``J_s`` (6 x n) maps joint velocities to the spatial twist
``[v_s; ω_s]``, where ω_s is the end effector's angular velocity and v_s the velocity of the
(extended) end-effector body point at the world origin, ``v_s = v_ee - ω_s × p_ee``.
"""

from __future__ import annotations

import threading
from collections.abc import Sequence
from pathlib import Path
from typing import NamedTuple

import mink
import mujoco
import numpy as np
from numpy.typing import ArrayLike, NDArray

from .._checks import as_vector
from ..errors import (
    InvalidConfigurationError,
    InvalidInputError,
    InvalidRobotError,
    UnknownChoiceError,
)
from .joints import (
    DEFAULT_ACCELERATION_LIMITS,
    DEFAULT_VELOCITY_LIMITS,
    MJ_JOINT_TYPES,
    assumed_limits,
    check_ranges,
    home_configuration,
    limit_unlimited_hinges,
    numeric_limits,
    robot_joints,
    warn_assumed,
)
from .mjcf import ACCELERATION_LIMIT_PREFIX, VELOCITY_LIMIT_PREFIX, compile_spec
from .screws import EE_SITE, LINK_RADIUS, screw_chain_mjcf
from .source import ModelSource, read_text
from .urdf import add_urdf_velocity_limits

_IDENTITY = np.eye(4)


class Robot:
    """A serial chain of revolute and prismatic joints moving an end-effector site.

    The robot's joints are a subset of a MuJoCo model's joints (a scene may hold others, e.g. a
    door hinge; those stay at ``model.qpos0``). Joint vectors ``q`` have the robot's ``n``
    entries in the order of ``names``.

    Each thread gets its own :class:`mujoco.MjData` (made on its first call), so one Robot may
    be used, and planned with, from several threads at once. Copies for other processes come
    from :mod:`pickle` (or :func:`copy.deepcopy`): a Robot pickles as the model text it was parsed
    from, its end-effector site and its joints, and is rebuilt from them with the same changes
    (see :meth:`__reduce__`), so the copy's model, spec and forward kinematics equal the
    original's bit for bit.

    Attributes:
        model: The MuJoCo model.
        data: The MuJoCo data that kinematics are computed in (the calling thread's own).
        ee_site: Name of the end-effector site; ``site_id`` its id.
        n: Number of robot joints.
        names: Joint names.
        joint_types: ``"revolute"`` or ``"prismatic"`` per joint.
        lower: Lower joint limits (rad or m), finite.
        upper: Upper joint limits (rad or m), finite.
        velocity_limits: Joint speed limits (rad/s or m/s), positive.
        acceleration_limits: Joint acceleration limits (rad/s² or m/s²), positive; used by
            :func:`sclerp_qp.time_parameterize`.
        assumed_limits: The joints whose model gives no speed or acceleration limit, where the
            defaults stand in (:class:`~sclerp_qp.robot.joints.AssumedLimits`; loading such a
            model file warns).
        qpos_adr: Index of each robot joint in ``model.qpos``.
        dof_adr: Index of each robot joint in ``model.qvel`` (Jacobian columns).
    """

    def __init__(
        self,
        spec: mujoco.MjSpec,
        ee_site: str,
        joints: Sequence[str] | None = None,
        xml: str | None = None,
        source: ModelSource | None = None,
        model: mujoco.MjModel | None = None,
    ) -> None:
        """Build a Robot from a spec that it may modify. Use the ``from_*`` constructors.

        Args:
            spec: The model specification (owned by the new Robot from now on).
            ee_site: A site name, or a body name (a site of that name is then added at the body's
                frame; URDF files have no sites).
            joints: Robot joint names; None takes every hinge and slide joint between the world
                and ``ee_site``, from the base to the tip.
            xml: The MJCF text ``spec`` was parsed from, returned by :meth:`to_mjcf` as long as
                the spec is not changed here.
            source: What ``spec`` was parsed from, unchanged, for pickling (None: MuJoCo's
                XML of the spec and the compiled model are pickled instead).
            model: The compiled model to use instead of compiling ``spec`` (a pickled copy's:
                the original's model, bit for bit, where ``spec`` is its six-digit XML).
        """
        if not (isinstance(ee_site, str) and ee_site):
            raise InvalidRobotError(f"ee_site must be a site or body name (str), got {ee_site!r}")
        if joints is not None and (
            isinstance(joints, str) or not all(isinstance(j, str) for j in joints)
        ):
            raise InvalidRobotError(f"joints must be a list of joint names, got {joints!r}")
        if spec.site(ee_site) is None:
            body = spec.body(ee_site)
            if body is None:
                frames = [s.name for s in spec.sites if s.name]
                frames += [b.name for b in spec.bodies if b.name and b.name != "world"]
                if not frames:
                    raise InvalidRobotError(
                        f"the model has no site or body named {ee_site!r} and no named site or "
                        "body; add <site name=...> at the end effector"
                    )
                raise UnknownChoiceError("end-effector site or body", ee_site, frames)
            body.add_site(name=ee_site)
            xml = None
        for i, joint in enumerate(spec.joints):
            if not joint.name:
                joint.name = f"joint{i}"
                xml = None
        model, massless = (model, False) if model is not None else compile_spec(spec)
        if massless:
            xml = None
        site_id = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SITE, ee_site)
        joint_ids = robot_joints(model, site_id, ee_site, joints)

        check_ranges(spec, model, joint_ids)
        if limit_unlimited_hinges(spec, model, joint_ids):
            model, _ = compile_spec(spec)
            xml = None

        self._spec = spec
        self._xml = xml
        self._source = source
        self._joints = None if joints is None else tuple(joints)
        self.model = model
        self.ee_site = ee_site
        self.site_id = int(site_id)
        self.n = len(joint_ids)
        self.names = tuple(model.joint(j).name for j in joint_ids)
        self.joint_types = tuple(MJ_JOINT_TYPES[int(model.jnt_type[j])] for j in joint_ids)
        self.qpos_adr = _frozen(model.jnt_qposadr[joint_ids].astype(np.intp))
        self.dof_adr = _frozen(model.jnt_dofadr[joint_ids].astype(np.intp))
        self.lower = _frozen(model.jnt_range[joint_ids, 0].astype(float))
        self.upper = _frozen(model.jnt_range[joint_ids, 1].astype(float))
        self.velocity_limits = _frozen(
            numeric_limits(
                model, self.names, self.joint_types, VELOCITY_LIMIT_PREFIX, DEFAULT_VELOCITY_LIMITS
            )
        )
        self.acceleration_limits = _frozen(
            numeric_limits(
                model,
                self.names,
                self.joint_types,
                ACCELERATION_LIMIT_PREFIX,
                DEFAULT_ACCELERATION_LIMITS,
            )
        )
        self.assumed_limits = assumed_limits(model, self.names)
        self._q_home = _frozen(home_configuration(model, self.qpos_adr, self.lower, self.upper))
        self._qpos_index = _as_index(self.qpos_adr)
        self._dof_index = _as_index(self.dof_adr)
        self._site_body = int(model.site_bodyid[site_id])
        self._origin = np.zeros(3)
        self._local = threading.local()
        self._workspace()

    # -- constructors ---------------------------------------------------------------------------

    @classmethod
    def from_screws(
        cls,
        axes: ArrayLike,
        points: Sequence[ArrayLike | None] | ArrayLike,
        home: ArrayLike,
        lower: ArrayLike,
        upper: ArrayLike,
        joint_types: Sequence[str] | None = None,
        names: Sequence[str] | None = None,
        velocity_limits: ArrayLike | None = None,
        acceleration_limits: ArrayLike | None = None,
        *,
        link_radius: float = LINK_RADIUS,
        model_name: str = "arm",
    ) -> Robot:
        """Build an arm from its screw description (the seed's input, Lynch & Park's PoE).

        Forward kinematics are ``T_world_ee(q) = exp([S_1] q_1) ... exp([S_n] q_n) · M``, realised
        exactly by the MJCF that :func:`~sclerp_qp.robot.screws.screw_chain_mjcf` generates (the
        end-effector site ``"ee"`` at ``M``; capsules join consecutive joint points so the arm is
        visible and can collide with the environment).

        Args:
            axes: (n, 3) joint axes ω_i, base frame, q = 0. Each must be a unit vector (within
                :data:`~sclerp_qp.robot.screws.AXIS_TOLERANCE`); a prismatic joint slides along
                its axis.
            points: n points q_i on the axes (base frame, q = 0). Required for revolute joints;
                a prismatic joint's entry may be None and only places its link's geometry.
            home: 4x4 home pose M = ``T_world_ee`` at q = 0 (the seed's gst0).
            lower: (n,) lower limits (rad or m), finite. q = 0 need not lie inside the limits.
            upper: (n,) upper limits (rad or m), finite. A joint with ``lower == upper`` is
                locked at that value: it stays in the model but is no joint of the robot, whose
                ``n``, ``names`` and ``q`` count the others
                (:mod:`~sclerp_qp.robot.screws`).
            joint_types: ``"revolute"`` / ``"prismatic"`` per joint (default: all revolute).
            names: Joint names (default ``j0, j1, ...``).
            velocity_limits: (n,) speed limits in :data:`~sclerp_qp.robot.screws.RATE_RANGE`
                (default: :data:`~sclerp_qp.robot.joints.DEFAULT_VELOCITY_LIMITS` by joint type).
            acceleration_limits: (n,) acceleration limits in the same range (default:
                :data:`~sclerp_qp.robot.joints.DEFAULT_ACCELERATION_LIMITS` by joint type).
            link_radius: Capsule radius (m) of the link geometry, positive, at most
                :data:`~sclerp_qp.robot.screws.MAX_LINK_RADIUS`.
            model_name: The MJCF model name, a non-empty string.

        Raises:
            InvalidRobotError: Lists of different lengths, a zero or non-unit axis, a revolute
                joint without a point, a point or home position beyond
                :data:`~sclerp_qp.robot.screws.MAX_EXTENT`, lower > upper, every joint locked,
                a bad name, speed or acceleration limit, link radius or model name.
            UnknownChoiceError: An unknown joint type.
            InvalidTransformError: ``home`` is not a rigid transform.
        """
        chain = screw_chain_mjcf(
            axes,
            points,
            home,
            lower,
            upper,
            joint_types,
            names,
            velocity_limits,
            acceleration_limits,
            link_radius=link_radius,
            model_name=model_name,
        )
        spec = mujoco.MjSpec.from_string(chain.xml)
        return cls(spec, EE_SITE, chain.joints, xml=chain.xml, source=ModelSource(chain.xml))

    @classmethod
    def from_mjcf(
        cls, path_or_xml: str | Path, ee_site: str, joints: Sequence[str] | None = None
    ) -> Robot:
        """Load an arm from an MJCF (or URDF) file, or from MJCF text.

        Limits come from the joint ranges; a hinge without one gets
        ±:data:`UNLIMITED_HINGE_RANGE`, a slide joint without one is refused. Speed limits come
        from ``<numeric name="velocity_limit/<joint>">`` entries (as :meth:`to_mjcf` writes them),
        else from a URDF's ``<limit velocity=...>``, else :data:`DEFAULT_VELOCITY_LIMITS`;
        acceleration limits from ``<numeric name="acceleration_limit/<joint>">``, else
        :data:`DEFAULT_ACCELERATION_LIMITS` (URDF has no acceleration limit).

        Args:
            path_or_xml: A file path, or a string starting with ``<`` holding MJCF.
            ee_site: The end-effector site (or a body; a site is then added at its frame).
            joints: The robot's joints in order; None takes every hinge and slide joint on the
                chain from the world to ``ee_site`` (other joints of a scene, such as a door
                hinge, are left out).

        Raises:
            InvalidRobotError: If the file is missing or MuJoCo cannot parse or compile it (with
                MuJoCo's message), or the joints are unsuitable.
            UnknownChoiceError: If ``ee_site`` or a joint name does not exist (lists the names).
        """
        if not isinstance(path_or_xml, (str, Path)):
            raise InvalidRobotError(
                f"path_or_xml must be a file path or MJCF text, got {type(path_or_xml).__name__}"
            )
        text = str(path_or_xml)
        if isinstance(path_or_xml, str) and text.lstrip().startswith("<"):
            try:
                spec = mujoco.MjSpec.from_string(text)
            except ValueError as exc:
                raise InvalidRobotError(f"MuJoCo cannot parse the MJCF text: {exc}") from exc
            add_urdf_velocity_limits(spec, text, "the model text")
            robot = cls(spec, ee_site, joints, xml=text, source=ModelSource(text))
            return _warned(robot, "the model text")
        path = Path(path_or_xml)
        if path.is_dir():
            raise InvalidRobotError(f"model file {str(path)!r} is a directory, not a file")
        if not path.is_file():
            raise InvalidRobotError(f"model file {str(path)!r} does not exist")
        try:
            # MuJoCo picks its decoder by the exact extension: .mjcf, .XML, .URDF are parsed
            # from their text (meshes still relative to the file).
            if path.suffix not in (".xml", ".urdf"):
                spec = mujoco.MjSpec.from_string(path.read_text())
                spec.modelfiledir = str(path.resolve().parent) + "/"
            else:
                spec = mujoco.MjSpec.from_file(str(path))
        except ValueError as exc:
            raise InvalidRobotError(f"MuJoCo cannot parse {str(path)!r}: {exc}") from exc
        text = read_text(str(path))
        if path.suffix.lower() == ".urdf" and text is not None:
            add_urdf_velocity_limits(spec, text, repr(str(path)))
        source = None if text is None else ModelSource(text, str(path.resolve()))
        return _warned(cls(spec, ee_site, joints, source=source), repr(path.name))

    @classmethod
    def from_spec(
        cls, spec: mujoco.MjSpec, ee_site: str, joints: Sequence[str] | None = None
    ) -> Robot:
        """Build an arm from a MuJoCo spec, e.g. ``robot.spec`` with obstacle geoms added.

        ``spec`` is copied; the Robot never changes the caller's spec. Arguments and errors as in
        :meth:`from_mjcf`. Such a Robot has no model text of its own: it pickles as MuJoCo's XML
        of the spec, which rounds numbers to six significant digits, and its compiled model
        (MuJoCo's binary), so a copy's model, limits and kinematics equal the original's bit for
        bit. Only the copy's :attr:`spec` is the six-digit one, and with it what is compiled from
        the spec: the obstacle-clearance model of ``obstacles`` (geometry to about 1e-6 m).
        """
        return _warned(cls(spec.copy(), ee_site, joints), "the spec")

    # -- accessors ------------------------------------------------------------------------------

    @property
    def spec(self) -> mujoco.MjSpec:
        """A fresh copy of the model specification, free to edit and pass to :meth:`from_spec`."""
        return self._spec.copy()

    @property
    def q_home(self) -> NDArray[np.float64]:
        """The home configuration: the robot joints in the model's keyframe ``home`` if it has
        one inside the limits (Menagerie models do), else ``model.qpos0`` (zeros for screw
        arms)."""
        return self._q_home.copy()

    def to_mjcf(self) -> str:
        """The robot's MJCF.

        Robots made by :meth:`from_screws` (or from MJCF text) return that text verbatim, at full
        precision, unless the Robot had to change the model (a site added at a body, a range
        given to an unlimited hinge, a name to an unnamed joint). Otherwise this is MuJoCo's
        serialisation of the spec, which rounds numbers to six significant digits.
        """
        return self._xml if self._xml is not None else self._spec.to_xml()

    def __repr__(self) -> str:
        return f"Robot(n={self.n}, names={self.names}, ee_site={self.ee_site!r})"

    def __reduce__(self) -> tuple:
        """Pickle as ``(model source, ee_site, joints, verbatim MJCF?)``, not as MuJoCo objects.

        The copy is built from the same text with the same ``ee_site`` and ``joints`` arguments,
        so the constructor makes the same changes (a site at a body, ranges of unlimited hinges)
        and compiles the same model. A Robot from :meth:`from_spec` pickles MuJoCo's XML of its
        spec (six significant digits) and the compiled model itself, which the copy uses.
        """
        if self._source is not None:
            return (_unpickle, (self._source, self.ee_site, self._joints, self._xml is not None))
        source = ModelSource(self._spec.to_xml())
        return (_unpickle, (source, self.ee_site, self._joints, False, self.model))

    # -- configurations -------------------------------------------------------------------------

    def check_q(self, q: ArrayLike, name: str = "q") -> NDArray[np.float64]:
        """Return ``q`` as a float vector of length n.

        Raises:
            InvalidConfigurationError: If ``q`` has the wrong length or a NaN or inf entry.
        """
        try:
            return as_vector(q, self.n, name)
        except InvalidInputError as exc:
            raise InvalidConfigurationError(str(exc)) from exc

    def qpos(self, q: ArrayLike) -> NDArray[np.float64]:
        """The model's full ``qpos`` (nq,): ``model.qpos0`` with the robot's joints at ``q``.

        Joints that are not the robot's (a door hinge of the scene) stay at ``model.qpos0``.
        """
        qpos = self.model.qpos0.copy()
        qpos[self.qpos_adr] = self.check_q(q)
        return qpos

    def configuration(self, q: ArrayLike | None = None) -> mink.Configuration:
        """A ``mink.Configuration`` of :attr:`model` at :meth:`qpos` ``(q)`` (``q_home`` if None).

        One Configuration is kept per Robot and thread and updated on every call (like
        :attr:`data`), so hold on to the values you need, not to the object, across calls. Use it
        to set a mink task's target, e.g. ``posture.set_target(robot.configuration(q_ref).q)``.
        """
        configuration = getattr(self._local, "configuration", None)
        if configuration is None:
            configuration = self._local.configuration = mink.Configuration(self.model)
        configuration.update(self.qpos(self.q_home if q is None else q))
        return configuration

    def limit_violation(self, q: ArrayLike) -> NDArray[np.float64]:
        """Per joint, how far ``q`` lies outside ``[lower, upper]`` (0 inside; rad or m)."""
        q = self.check_q(q)
        return np.maximum(self.lower - q, 0.0) + np.maximum(q - self.upper, 0.0)

    def clip(self, q: ArrayLike) -> NDArray[np.float64]:
        """``q`` clipped into ``[lower, upper]``."""
        return np.clip(self.check_q(q), self.lower, self.upper)

    # -- kinematics -----------------------------------------------------------------------------

    @property
    def data(self) -> mujoco.MjData:
        """The calling thread's MuJoCo data (kinematics of that thread's last call)."""
        return self._workspace().data

    def _workspace(self) -> _Workspace:
        ws = getattr(self._local, "ws", None)
        if ws is None:
            ws = self._local.ws = _Workspace.of(self.model, self.site_id)
        return ws

    def fk(self, q: ArrayLike) -> NDArray[np.float64]:
        """Forward kinematics: the 4x4 pose ``T_world_ee`` at ``q``."""
        q = self.check_q(q)
        ws = self._workspace()
        ws.qpos[self._qpos_index] = q
        mujoco.mj_kinematics(self.model, ws.data)
        return ws.site_pose()

    def jacobian(self, q: ArrayLike) -> NDArray[np.float64]:
        """The 6 x n spatial Jacobian ``J_s(q)``: ``[v_s; ω_s] = J_s q̇``."""
        return self.kinematics(self.check_q(q))[1]

    def kinematics(self, q: NDArray[np.float64]) -> tuple[NDArray, NDArray]:
        """``(T_world_ee, J_s)`` at ``q`` without checking ``q``: the fast path for inner loops.

        Args:
            q: A float vector of length n (not validated).

        Returns:
            The 4x4 end-effector pose and the 6 x n spatial Jacobian, both fresh arrays.
        """
        ws = self._workspace()
        m, d = self.model, ws.data
        ws.qpos[self._qpos_index] = q
        mujoco.mj_kinematics(m, d)
        mujoco.mj_comPos(m, d)
        # The Jacobian of the body point at the world origin is the spatial Jacobian directly.
        mujoco.mj_jac(m, d, ws.jacp, ws.jacr, self._origin, self._site_body)
        J = np.empty((6, self.n))
        J[:3] = ws.jacp[:, self._dof_index]
        J[3:] = ws.jacr[:, self._dof_index]
        return ws.site_pose(), J


class _Workspace(NamedTuple):
    """One thread's MjData and views into it (cheaper to read than ``data.*`` on every call)."""

    data: mujoco.MjData
    qpos: NDArray
    site_R: NDArray
    site_p: NDArray
    jacp: NDArray
    jacr: NDArray

    @classmethod
    def of(cls, model: mujoco.MjModel, site_id: int) -> _Workspace:
        data = mujoco.MjData(model)
        mujoco.mj_kinematics(model, data)
        return cls(
            data,
            data.qpos,
            data.site_xmat[site_id].reshape(3, 3),
            data.site_xpos[site_id],
            np.zeros((3, model.nv)),
            np.zeros((3, model.nv)),
        )

    def site_pose(self) -> NDArray[np.float64]:
        T = _IDENTITY.copy()
        T[:3, :3] = self.site_R
        T[:3, 3] = self.site_p
        return T


# -- helpers ------------------------------------------------------------------------------------


def _unpickle(
    source: ModelSource,
    ee_site: str,
    joints: tuple[str, ...] | None,
    verbatim: bool,
    model: mujoco.MjModel | None = None,
) -> Robot:
    """The Robot that :meth:`Robot.__reduce__` describes.

    With ``model`` (a :meth:`Robot.from_spec` robot's), ``source`` is MuJoCo's XML of the spec:
    the copy keeps no source, so that it pickles the same way again.
    """
    if model is not None:
        return Robot(source.parse(), ee_site, joints, model=model)
    return Robot(source.parse(), ee_site, joints, source.text if verbatim else None, source)


def _warned(robot: Robot, label: str) -> Robot:
    """``robot``, after a warning if its model leaves speed or acceleration limits to defaults."""
    warn_assumed(robot.assumed_limits, label)
    return robot


def _frozen(a: NDArray) -> NDArray:
    a = np.array(a)
    a.setflags(write=False)
    return a


def _as_index(adr: NDArray[np.intp]) -> slice | NDArray[np.intp]:
    """A slice when the addresses are consecutive (faster to index with), else the array."""
    if np.array_equal(adr, np.arange(adr[0], adr[0] + len(adr))):
        return slice(int(adr[0]), int(adr[0]) + len(adr))
    return adr
