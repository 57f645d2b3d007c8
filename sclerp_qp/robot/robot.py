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

import math
import textwrap
import threading
import warnings
import xml.etree.ElementTree as ET
from collections.abc import Sequence
from pathlib import Path
from typing import NamedTuple

import mink
import mujoco
import numpy as np
from numpy.typing import ArrayLike, NDArray

from .._checks import as_array, as_transform, as_vector
from ..errors import (
    InvalidConfigurationError,
    InvalidInputError,
    InvalidRobotError,
    UnknownChoiceError,
)

JOINT_TYPES = ("revolute", "prismatic")
"""The joint types of a serial chain: a MuJoCo hinge or slide joint."""

AXIS_TOLERANCE = 1e-6
"""Largest | |ω| - 1 | accepted for a joint axis. Axes within it are renormalised exactly;
axes outside it are refused rather than silently rescaled (a non-unit screw axis changes what a
joint value means)."""

DEFAULT_VELOCITY_LIMITS = {"revolute": math.pi, "prismatic": 0.5}
"""Joint speed limit (rad/s, m/s) used when a model gives none."""

UNLIMITED_HINGE_RANGE = 2.0 * math.pi
"""An MJCF hinge without a range is given [-2π, 2π] rad (one full turn either way; written as
±360 in a file whose ``<compiler angle>`` is degree, MuJoCo's default), written into the model so
that mink sees the same limits. A slide joint without a range is refused."""

MAX_LIMIT = 1e4
"""Largest |joint limit| (rad or m) accepted: wider limits are not a joint's, and their
differences overflow."""

MASSLESS_MASS, MASSLESS_INERTIA = 1e-6, 1e-12
"""Mass (kg) and inertia (kg m²) given to the bodies of a kinematics-only model (no inertials),
which MuJoCo's compiler would refuse; kinematics do not depend on them."""

DEFAULT_ACCELERATION_LIMITS = {"revolute": 2.0 * math.pi, "prismatic": 1.0}
"""Joint acceleration limit (rad/s², m/s²) used when a model gives none: the default speed
(:data:`DEFAULT_VELOCITY_LIMITS`) is reached from rest in 0.5 s."""

VELOCITY_LIMIT_PREFIX = "velocity_limit/"
"""Joint speed limits travel in the MJCF as ``<numeric name="velocity_limit/<joint>">``."""

ACCELERATION_LIMIT_PREFIX = "acceleration_limit/"
"""Joint acceleration limits travel in the MJCF as
``<numeric name="acceleration_limit/<joint>">``."""

EE_SITE = "ee"
"""Name of the end-effector site that :meth:`Robot.from_screws` creates."""

LINK_RADIUS = 0.04
"""Default radius (m) of the capsules that :meth:`Robot.from_screws` draws along the chain."""

ROBOT_CONTYPE, ROBOT_CONAFFINITY = 2, 1
"""Collision bits of robot geoms: they touch environment geoms but not each other."""

ENVIRONMENT_CONTYPE, ENVIRONMENT_CONAFFINITY = 1, 2
"""Collision bits of static scene geoms (doors, obstacles): they touch robot geoms only."""

_MIN_LINK_LENGTH = 1e-6
_IDENTITY = np.eye(4)
_LINK_COLORS = ("0.80 0.20 0.15 1", "0.25 0.25 0.28 1")
_MJ_TYPES = {
    int(mujoco.mjtJoint.mjJNT_HINGE): "revolute",
    int(mujoco.mjtJoint.mjJNT_SLIDE): "prismatic",
}


class ModelSource(NamedTuple):
    """The model text a Robot was parsed from: what a pickled Robot is rebuilt from.

    Attributes:
        text: The MJCF (or URDF) text, verbatim.
        path: The file it was read from, or None. Where that file still holds ``text`` it is
            parsed from there, so that includes and meshes beside it resolve.
    """

    text: str
    path: str | None = None

    def parse(self) -> mujoco.MjSpec:
        """A fresh spec parsed from the source.

        Raises:
            InvalidRobotError: If MuJoCo cannot parse it (e.g. the file is not on this machine
                and the text includes other files).
        """
        if self.path is not None and _reads(self.path) == self.text:
            try:
                spec = mujoco.MjSpec.from_file(self.path)
            except ValueError as exc:
                raise InvalidRobotError(f"MuJoCo cannot parse {self.path!r}: {exc}") from exc
        else:
            try:
                spec = mujoco.MjSpec.from_string(self.text)
            except ValueError as exc:
                moved = "" if self.path is None else f" ({self.path!r} is not here as it was)"
                raise InvalidRobotError(
                    f"MuJoCo cannot parse the pickled model text{moved}: {exc}"
                ) from exc
        _add_urdf_velocity_limits(spec, self.text, "the pickled model text")
        return spec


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
                sites = [s.name for s in spec.sites if s.name]
                if not sites:
                    raise InvalidRobotError(
                        f"the model has no site or body named {ee_site!r} and no named sites; "
                        "add <site name=...> at the end effector"
                    )
                raise UnknownChoiceError("end-effector site", ee_site, sites)
            body.add_site(name=ee_site)
            xml = None
        for i, joint in enumerate(spec.joints):
            if not joint.name:
                joint.name = f"joint{i}"
                xml = None
        model, massless = (model, False) if model is not None else _compile(spec)
        if massless:
            xml = None
        site_id = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SITE, ee_site)
        joint_ids = _robot_joints(model, site_id, ee_site, joints)

        _check_ranges(spec, model, joint_ids)
        unlimited = [j for j in joint_ids if not model.jnt_limited[j]]
        full_turn = 360.0 if spec.compiler.degree else UNLIMITED_HINGE_RANGE
        for j in unlimited:
            name = model.joint(j).name
            if model.jnt_type[j] == mujoco.mjtJoint.mjJNT_SLIDE:
                raise InvalidRobotError(
                    f'slide joint {name!r} has no range; give it range="lower upper" (m)'
                )
            spec.joint(name).range = [-full_turn, full_turn]
            spec.joint(name).limited = mujoco.mjtLimited.mjLIMITED_TRUE
        if unlimited:
            model, _ = _compile(spec)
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
        self.joint_types = tuple(_MJ_TYPES[int(model.jnt_type[j])] for j in joint_ids)
        self.qpos_adr = _frozen(model.jnt_qposadr[joint_ids].astype(np.intp))
        self.dof_adr = _frozen(model.jnt_dofadr[joint_ids].astype(np.intp))
        self.lower = _frozen(model.jnt_range[joint_ids, 0].astype(float))
        self.upper = _frozen(model.jnt_range[joint_ids, 1].astype(float))
        self.velocity_limits = _frozen(
            _numeric_limits(
                model, self.names, self.joint_types, VELOCITY_LIMIT_PREFIX, DEFAULT_VELOCITY_LIMITS
            )
        )
        self.acceleration_limits = _frozen(
            _numeric_limits(
                model,
                self.names,
                self.joint_types,
                ACCELERATION_LIMIT_PREFIX,
                DEFAULT_ACCELERATION_LIMITS,
            )
        )
        self._q_home = _frozen(model.qpos0[self.qpos_adr].astype(float))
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

        Forward kinematics are ``T_world_ee(q) = exp([S_1] q_1) ... exp([S_n] q_n) · M`` with
        ``S_i = (-ω_i × q_i, ω_i)`` for a revolute joint and ``S_i = (ω_i, 0)`` for a prismatic
        one. The generated MJCF realises this exactly: one nested body per joint, every body frame
        at the world origin with identity orientation, joint i placed at q_i along ω_i, and the
        end-effector site (named ``"ee"``) at ``M`` in the last body. Capsules join consecutive
        joint points so the arm is visible and can collide with the environment.

        Args:
            axes: (n, 3) joint axes ω_i, base frame, q = 0. Each must be a unit vector (within
                :data:`AXIS_TOLERANCE`); a prismatic joint slides along its axis.
            points: n points q_i on the axes (base frame, q = 0). Required for revolute joints;
                a prismatic joint's entry may be None and only places its link's geometry.
            home: 4x4 home pose M = ``T_world_ee`` at q = 0 (the seed's gst0).
            lower: (n,) lower limits (rad or m), finite. q = 0 need not lie inside the limits.
            upper: (n,) upper limits (rad or m), finite.
            joint_types: ``"revolute"`` / ``"prismatic"`` per joint (default: all revolute).
            names: Joint names (default ``j0, j1, ...``).
            velocity_limits: (n,) positive speed limits (default: :data:`DEFAULT_VELOCITY_LIMITS`
                by joint type).
            acceleration_limits: (n,) positive acceleration limits (default:
                :data:`DEFAULT_ACCELERATION_LIMITS` by joint type).
            link_radius: Capsule radius (m) of the link geometry.
            model_name: The MJCF model name.

        Raises:
            InvalidRobotError: Lists of different lengths, a zero or non-unit axis, a revolute
                joint without a point, lower > upper, a bad name, speed or acceleration limit.
            UnknownChoiceError: An unknown joint type.
            InvalidTransformError: ``home`` is not a rigid transform.
        """
        for key, value in (("names", names), ("joint_types", joint_types)):
            if isinstance(value, str):
                raise InvalidRobotError(
                    f"{key} must be a list of strings, got the string {value!r}"
                )
        n = _chain_length(
            axes=axes,
            points=points,
            lower=lower,
            upper=upper,
            joint_types=joint_types,
            names=names,
            velocity_limits=velocity_limits,
            acceleration_limits=acceleration_limits,
        )
        names = tuple(f"j{i}" for i in range(n)) if names is None else tuple(names)
        if len(set(names)) != n or not all(isinstance(s, str) and s for s in names):
            raise InvalidRobotError(f"joint names must be distinct non-empty strings, got {names}")
        types = ("revolute",) * n if joint_types is None else tuple(joint_types)
        for name, kind in zip(names, types, strict=True):
            if kind not in JOINT_TYPES:
                raise UnknownChoiceError(f"type of joint {name!r}", kind, JOINT_TYPES)
        omegas = _unit_axes(as_array(axes, "axes", (n, 3)), names)
        anchors = _anchors(points, types, names)
        M = as_transform(home, "home")
        lo = as_vector(lower, n, "lower")
        hi = as_vector(upper, n, "upper")
        for name, a, b in zip(names, lo, hi, strict=True):
            if a > b:
                raise InvalidRobotError(f"joint {name!r}: lower limit {a:g} > upper limit {b:g}")
            if max(abs(a), abs(b)) > MAX_LIMIT:
                raise InvalidRobotError(
                    f"joint {name!r}: limits [{a:g}, {b:g}] exceed +-{MAX_LIMIT:g} (rad or m)"
                )
        if velocity_limits is None:
            speeds = np.array([DEFAULT_VELOCITY_LIMITS[k] for k in types])
        else:
            speeds = as_vector(velocity_limits, n, "velocity_limits")
        for name, s in zip(names, speeds, strict=True):
            if s <= 0.0:
                raise InvalidRobotError(f"joint {name!r}: velocity limit {s:g} must be positive")
        if acceleration_limits is None:
            accels = np.array([DEFAULT_ACCELERATION_LIMITS[k] for k in types])
        else:
            accels = as_vector(acceleration_limits, n, "acceleration_limits")
        for name, a in zip(names, accels, strict=True):
            if a <= 0.0:
                raise InvalidRobotError(
                    f"joint {name!r}: acceleration limit {a:g} must be positive"
                )
        if not link_radius > 0.0:
            raise InvalidRobotError(f"link_radius must be positive, got {link_radius}")

        xml = _screw_chain_mjcf(
            model_name, names, types, omegas, anchors, M, lo, hi, speeds, accels, link_radius
        )
        return cls(mujoco.MjSpec.from_string(xml), EE_SITE, xml=xml, source=ModelSource(xml))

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
            _add_urdf_velocity_limits(spec, text, "the model text")
            return cls(spec, ee_site, joints, xml=text, source=ModelSource(text))
        path = Path(path_or_xml)
        if not path.is_file():
            raise InvalidRobotError(f"model file {str(path)!r} does not exist")
        try:
            if path.suffix.lower() == ".mjcf":  # MuJoCo picks its decoder by the extension
                spec = mujoco.MjSpec.from_string(path.read_text())
                spec.modelfiledir = str(path.resolve().parent) + "/"
            else:
                spec = mujoco.MjSpec.from_file(str(path))
        except ValueError as exc:
            raise InvalidRobotError(f"MuJoCo cannot parse {str(path)!r}: {exc}") from exc
        text = _reads(str(path))
        if path.suffix.lower() == ".urdf" and text is not None:
            _add_urdf_velocity_limits(spec, text, repr(str(path)))
        source = None if text is None else ModelSource(text, str(path.resolve()))
        return cls(spec, ee_site, joints, source=source)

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
        return cls(spec.copy(), ee_site, joints)

    # -- accessors ------------------------------------------------------------------------------

    @property
    def spec(self) -> mujoco.MjSpec:
        """A fresh copy of the model specification, free to edit and pass to :meth:`from_spec`."""
        return self._spec.copy()

    @property
    def q_home(self) -> NDArray[np.float64]:
        """The home configuration, ``model.qpos0`` of the robot joints (zeros for screw arms)."""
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


def _reads(path: str) -> str | None:
    """The text of the file at ``path``, or None if it cannot be read as text."""
    try:
        return Path(path).read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError):
        return None


def _frozen(a: NDArray) -> NDArray:
    a = np.array(a)
    a.setflags(write=False)
    return a


def _as_index(adr: NDArray[np.intp]) -> slice | NDArray[np.intp]:
    """A slice when the addresses are consecutive (faster to index with), else the array."""
    if np.array_equal(adr, np.arange(adr[0], adr[0] + len(adr))):
        return slice(int(adr[0]), int(adr[0]) + len(adr))
    return adr


def _compile(spec: mujoco.MjSpec) -> tuple[mujoco.MjModel, bool]:
    """The compiled model, and whether massless bodies had to be given a small inertia."""
    try:
        return spec.compile(), False
    except ValueError as exc:
        if "mass and inertia" not in str(exc):
            raise InvalidRobotError(f"MuJoCo cannot compile the model: {exc}") from exc
    spec.compiler.boundmass = max(spec.compiler.boundmass, MASSLESS_MASS)
    spec.compiler.boundinertia = max(spec.compiler.boundinertia, MASSLESS_INERTIA)
    warnings.warn(
        f"the model has moving bodies without mass or inertia (kinematics only); they are given "
        f"{MASSLESS_MASS:g} kg and {MASSLESS_INERTIA:g} kg m^2 (compiler boundmass and "
        "boundinertia), which does not change the kinematics",
        stacklevel=4,
    )
    try:
        return spec.compile(), True
    except ValueError as exc:
        raise InvalidRobotError(f"MuJoCo cannot compile the model: {exc}") from exc


def _check_ranges(spec: mujoco.MjSpec, model: mujoco.MjModel, joint_ids: list[int]) -> None:
    """Refuse a range with lower > upper (MuJoCo leaves it unlimited) or beyond :data:`MAX_LIMIT`;
    warn when hinge ranges look like radians in a file whose angles are degrees."""
    degree_like = []
    for j in joint_ids:
        name = model.joint(j).name
        lo, hi = (float(x) for x in spec.joint(name).range)
        limited = spec.joint(name).limited
        given = limited == mujoco.mjtLimited.mjLIMITED_TRUE or (
            limited == mujoco.mjtLimited.mjLIMITED_AUTO and (lo, hi) != (0.0, 0.0)
        )
        if given and lo > hi:
            raise InvalidRobotError(
                f'joint {name!r}: range="{lo:g} {hi:g}" has lower > upper; give "lower upper"'
            )
        lower, upper = model.jnt_range[j]
        if model.jnt_limited[j] and max(abs(lower), abs(upper)) > MAX_LIMIT:
            raise InvalidRobotError(
                f"joint {name!r}: limits [{lower:g}, {upper:g}] exceed +-{MAX_LIMIT:g} (rad or m)"
            )
        hinge = model.jnt_type[j] == mujoco.mjtJoint.mjJNT_HINGE
        if hinge and model.jnt_limited[j] and 0.0 < max(abs(lo), abs(hi)) <= 2.0 * math.pi:
            degree_like.append(f"{name} [{lo:g}, {hi:g}]")
    if (
        spec.compiler.degree
        and degree_like
        and len(degree_like)
        == sum(
            model.jnt_type[j] == mujoco.mjtJoint.mjJNT_HINGE and model.jnt_limited[j]
            for j in joint_ids
        )
    ):
        warnings.warn(
            "every hinge range is within +-2 pi although the model's angles are degrees "
            f"(MuJoCo's default): {', '.join(degree_like)} read as degrees; add "
            '<compiler angle="radian"/> if they are radians',
            stacklevel=4,
        )


def _robot_joints(
    model: mujoco.MjModel, site_id: int, ee_site: str, joints: Sequence[str] | None
) -> list[int]:
    """Ids of the robot's joints: ``joints`` checked, or the hinge/slide chain to the site."""
    chain: list[int] = []
    body = int(model.site_bodyid[site_id])
    while body != 0:
        start, count = model.body_jntadr[body], model.body_jntnum[body]
        chain[:0] = range(start, start + count) if start >= 0 else []
        body = int(model.body_parentid[body])
    movable = [j for j in chain if int(model.jnt_type[j]) in _MJ_TYPES]
    if joints is None:
        if not movable:
            raise InvalidRobotError(f"site {ee_site!r} is not moved by any hinge or slide joint")
        return movable

    joints = list(joints)
    if not joints:
        raise InvalidRobotError("joints must name at least one joint")
    if len(set(joints)) != len(joints):
        raise InvalidRobotError(f"joints has duplicates: {joints}")
    all_names = [
        model.joint(j).name for j in range(model.njnt) if int(model.jnt_type[j]) in _MJ_TYPES
    ]
    ids = []
    for name in joints:
        j = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, name)
        if j < 0 or int(model.jnt_type[j]) not in _MJ_TYPES:
            raise UnknownChoiceError("hinge or slide joint", name, all_names)
        if j not in movable:
            raise InvalidRobotError(f"joint {name!r} does not move site {ee_site!r}")
        ids.append(j)
    return ids


def _numeric_limits(
    model: mujoco.MjModel,
    names: tuple[str, ...],
    types: tuple[str, ...],
    prefix: str,
    defaults: dict[str, float],
) -> NDArray[np.float64]:
    """Per-joint limits from ``<numeric name="<prefix><joint>">`` entries, else ``defaults``."""
    limits = np.array([defaults[k] for k in types])
    for i, name in enumerate(names):
        k = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_NUMERIC, prefix + name)
        if k < 0:
            continue
        value = model.numeric_data[model.numeric_adr[k]]
        if not (np.isfinite(value) and value > 0.0 and model.numeric_size[k] == 1):
            raise InvalidRobotError(f"numeric {prefix + name!r} must hold one positive number")
        limits[i] = value
    return limits


def _add_urdf_velocity_limits(spec: mujoco.MjSpec, text: str, label: str) -> None:
    """Copy a URDF's ``<limit velocity=...>`` into ``velocity_limit/<joint>`` numerics.

    MuJoCo's URDF import drops joint speeds; a zero or missing speed (URDF's "unspecified") is
    skipped, as is a joint that already has a numeric. Text whose root is not ``<robot>`` (MJCF)
    is left alone.

    Args:
        spec: The spec MuJoCo parsed from ``text``.
        text: The model text.
        label: What the error messages call the model (its path, or "the URDF text").
    """
    try:
        root = ET.fromstring(text)
    except ET.ParseError as exc:
        if "<robot" not in text:  # MJCF that MuJoCo's parser takes and ElementTree does not
            return
        raise InvalidRobotError(f"{label} is not valid XML: {exc}") from exc
    if root.tag != "robot":
        return
    present = {n.name for n in spec.numerics}
    for joint in root.iter("joint"):
        limit, name = joint.find("limit"), joint.get("name")
        if limit is None or not name or spec.joint(name) is None:
            continue
        try:
            speed = float(limit.get("velocity", "0"))
        except ValueError as exc:
            raise InvalidRobotError(
                f"{label}: joint {name!r} has a non-numeric velocity limit"
            ) from exc
        if speed > 0.0 and math.isfinite(speed) and VELOCITY_LIMIT_PREFIX + name not in present:
            spec.add_numeric(name=VELOCITY_LIMIT_PREFIX + name, data=[speed])


def _chain_length(**lists: object) -> int:
    """The common length of the given sequences (None entries skipped), else raise."""
    lengths = {}
    for key, value in lists.items():
        if value is None:
            continue
        try:
            lengths[key] = len(value)  # type: ignore[arg-type]
        except TypeError as exc:
            raise InvalidRobotError(
                f"{key} must be a sequence, got {type(value).__name__}"
            ) from exc
    if len(set(lengths.values())) > 1:
        listed = ", ".join(f"{k} {v}" for k, v in lengths.items())
        raise InvalidRobotError(f"lists of different lengths: {listed}")
    n = lengths["axes"]
    if n == 0:
        raise InvalidRobotError("axes is empty; a robot needs at least one joint")
    return n


def _unit_axes(axes: NDArray, names: tuple[str, ...]) -> NDArray:
    out = np.empty_like(axes)
    for i, (name, w) in enumerate(zip(names, axes, strict=True)):
        norm = float(np.linalg.norm(w))
        if norm < AXIS_TOLERANCE:
            raise InvalidRobotError(f"joint {name!r} has a zero axis {w.tolist()}")
        if abs(norm - 1.0) > AXIS_TOLERANCE:
            raise InvalidRobotError(
                f"joint {name!r} axis {w.tolist()} has norm {norm:.6g}; give a unit vector"
            )
        out[i] = w / norm
    return out


def _anchors(
    points: Sequence[ArrayLike | None] | ArrayLike, types: tuple[str, ...], names: tuple[str, ...]
) -> NDArray:
    """Points on the joint axes; a prismatic joint without one reuses the previous anchor."""
    anchors = np.zeros((len(names), 3))
    previous = np.zeros(3)
    for i, (name, kind) in enumerate(zip(names, types, strict=True)):
        p = points[i]  # type: ignore[index]
        missing = p is None or not np.all(np.isfinite(np.asarray(p, dtype=float)))
        if missing and kind == "revolute":
            raise InvalidRobotError(f"revolute joint {name!r} needs a point on its axis, got {p}")
        anchors[i] = previous if missing else as_array(p, f"points[{i}]", (3,))
        previous = anchors[i]
    return anchors


def mjcf_numbers(values: ArrayLike) -> str:
    """Numbers for an MJCF attribute, space separated, each the shortest decimal within one unit
    in the last place (``0.19135``, not ``0.19134999999999996``; 2π keeps every digit).
    Magnitudes below 1e-15 are written as ``0``."""
    out = []
    for x in np.atleast_1d(np.asarray(values, dtype=float)):
        x = 0.0 if abs(x) < 1e-15 else float(x)
        tol = float(np.spacing(abs(x)))
        for digits in range(1, 18):
            text = f"{x:.{digits}g}"
            if abs(float(text) - x) <= tol:
                break
        out.append(text)
    return " ".join(out)


def mjcf_comment(text: str, indent: int = 2) -> ET.Comment:
    """An XML comment holding ``text`` wrapped to 100 columns."""
    pad = " " * (indent + 2)
    body = textwrap.fill(text, width=100, initial_indent=pad, subsequent_indent=pad)
    return ET.Comment("\n" + body + "\n" + " " * indent)


def _screw_chain_mjcf(
    model_name: str,
    names: tuple[str, ...],
    types: tuple[str, ...],
    axes: NDArray,
    anchors: NDArray,
    home: NDArray,
    lower: NDArray,
    upper: NDArray,
    speeds: NDArray,
    accels: NDArray,
    radius: float,
) -> str:
    """MJCF whose forward kinematics equal the product of exponentials of the screw chain."""
    root = ET.Element("mujoco", model=model_name)
    root.append(
        mjcf_comment(
            "Generated by sclerp_qp.Robot.from_screws. Every body frame sits at the world origin"
            " with identity orientation, so at q = 0 all frames coincide and body i's pose is"
            " exp([S_1] q_1) ... exp([S_i] q_i); the site 'ee' is the home pose M."
        )
    )
    ET.SubElement(root, "compiler", angle="radian", autolimits="true")
    ET.SubElement(root, "option", gravity="0 0 0")
    visual = ET.SubElement(root, "visual")
    ET.SubElement(visual, "headlight", ambient="0.35 0.35 0.35", diffuse="0.6 0.6 0.6")
    default = ET.SubElement(root, "default")
    link = ET.SubElement(default, "default", {"class": "link"})
    ET.SubElement(
        link,
        "geom",
        type="capsule",
        size=mjcf_numbers(radius),
        contype=str(ROBOT_CONTYPE),
        conaffinity=str(ROBOT_CONAFFINITY),
        density="1000",
    )
    custom = ET.SubElement(root, "custom")
    for name, speed in zip(names, speeds, strict=True):
        ET.SubElement(
            custom, "numeric", name=VELOCITY_LIMIT_PREFIX + name, data=mjcf_numbers(speed)
        )
    for name, accel in zip(names, accels, strict=True):
        ET.SubElement(
            custom, "numeric", name=ACCELERATION_LIMIT_PREFIX + name, data=mjcf_numbers(accel)
        )

    parent = ET.SubElement(root, "worldbody")
    ET.SubElement(parent, "light", name="sun", pos="0 0 3", dir="0 0 -1", directional="true")
    ends = [*anchors[1:], home[:3, 3]]
    for i, name in enumerate(names):
        parent = ET.SubElement(parent, "body", name=f"{name}_link")
        joint = {
            "name": name,
            "axis": mjcf_numbers(axes[i]),
            "range": mjcf_numbers([lower[i], upper[i]]),
        }
        if types[i] == "revolute":
            joint.update(type="hinge", pos=mjcf_numbers(anchors[i]))
        else:
            joint.update(type="slide")
        ET.SubElement(parent, "joint", joint)
        rgba = _LINK_COLORS[i % 2]
        geom = {"name": f"{name}_geom", "class": "link", "rgba": rgba}
        if np.linalg.norm(ends[i] - anchors[i]) > _MIN_LINK_LENGTH:
            geom["fromto"] = mjcf_numbers([*anchors[i], *ends[i]])
        else:
            geom.update(type="sphere", pos=mjcf_numbers(anchors[i]))
        ET.SubElement(parent, "geom", geom)
    quat = np.empty(4)
    mujoco.mju_mat2Quat(quat, home[:3, :3].flatten())
    ET.SubElement(
        parent, "site", name=EE_SITE, pos=mjcf_numbers(home[:3, 3]), quat=mjcf_numbers(quat)
    )
    ET.indent(root, space="  ")
    return ET.tostring(root, encoding="unicode") + "\n"
