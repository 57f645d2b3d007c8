"""MuJoCo pictures of a planned motion: offscreen key frames, an animated GIF, the viewer.

Offscreen rendering needs an OpenGL context. On a machine without a display, set
``MUJOCO_GL=egl`` (a GPU or Mesa's EGL) or ``MUJOCO_GL=osmesa`` *before* Python starts, as MuJoCo
picks its backend when it is imported. Where no context can be made, :class:`RenderUnavailable`
says so and the callers skip the pictures.
"""

from __future__ import annotations

import os
from collections.abc import Sequence
from pathlib import Path

import mujoco
import numpy as np
from numpy.typing import NDArray
from PIL import Image

from ..errors import SclerpQPError
from .atomic import atomic_path

WIDTH, HEIGHT = 640, 480
GIF_WIDTH, GIF_HEIGHT = 480, 360
GIF_FRAMES = 60
"""Frames of an animated GIF (the rows are subsampled to this many)."""
GIF_SECONDS = 4.0
"""Length of a GIF of an untimed path (its rows shown evenly over this time)."""
GIF_FRAME_SECONDS = 0.04
"""Frame step of a GIF of a timed trajectory (25 fps), which then plays at the motion's real
speed: a multiple of the GIF format's 10 ms unit."""


BACKGROUND = ((1.0, 1.0, 1.0), (0.80, 0.86, 0.92))
"""The sky's gradient (top, horizon): a light background."""
EE_COLOUR = (1.0, 0.78, 0.05, 1.0)
GOAL_AXIS_LENGTH = 0.12
"""Length (m) of a goal frame's axes (x red, y green, z blue)."""
PEDESTAL_RADIUS = 0.07


def scene_model(
    spec: mujoco.MjSpec,
    ee_site: str,
    goals: Sequence[NDArray] = (),
    floor_z: float | None = None,
    translucent: Sequence[str] = (),
    obstacles: Sequence = (),
) -> mujoco.MjModel:
    """The model to render: ``spec`` with a light sky, a floor, the base, an end-effector marker
    and the goal frames added (none of them collide; ``qpos`` keeps its layout).

    Args:
        spec: A copy of the robot's (or scene's) spec; it is modified.
        ee_site: The end-effector site, marked with a yellow ball.
        goals: Goal poses ``T_world_ee`` (4x4), drawn as x/y/z axes.
        floor_z: Height of the floor (m); default 0, or just below the lowest goal. A model that
            has a plane already keeps it.
        translucent: Names of geoms drawn half transparent, so that what passes into them (the
            seed door task's hand entering the leaf) stays visible.
        obstacles: :class:`~sclerp_qp.Sphere`, ``Box``, ``Capsule`` primitives, drawn grey
            (names of scene geoms are skipped: those are in the model already).
    """
    probe = spec.compile()
    data = mujoco.MjData(probe)
    mujoco.mj_kinematics(probe, data)
    no_collision = {"contype": 0, "conaffinity": 0, "group": 0}

    sky = BACKGROUND
    spec.add_texture(
        name="render_sky",
        type=mujoco.mjtTexture.mjTEXTURE_SKYBOX,
        builtin=mujoco.mjtBuiltin.mjBUILTIN_GRADIENT,
        rgb1=list(sky[0]),
        rgb2=list(sky[1]),
        width=256,
        height=256,
    )
    spec.add_texture(
        name="render_grid",
        type=mujoco.mjtTexture.mjTEXTURE_2D,
        builtin=mujoco.mjtBuiltin.mjBUILTIN_CHECKER,
        rgb1=[0.62, 0.64, 0.67],
        rgb2=[0.52, 0.54, 0.57],
        width=300,
        height=300,
    )
    material = spec.add_material(name="render_floor", texrepeat=[6, 6], reflectance=0.05)
    material.textures[mujoco.mjtTextureRole.mjTEXROLE_RGB] = "render_grid"
    planes = [g for g in range(probe.ngeom) if probe.geom_type[g] == mujoco.mjtGeom.mjGEOM_PLANE]
    if planes:
        floor = float(data.geom_xpos[planes[0]][2])
        plane = spec.geom(mujoco.mj_id2name(probe, mujoco.mjtObj.mjOBJ_GEOM, planes[0]) or "")
        if plane is not None:
            plane.material, plane.rgba = "render_floor", [1.0, 1.0, 1.0, 1.0]
    else:
        low = min((float(T[2, 3]) for T in goals), default=0.0)
        floor = min(0.0, low - 0.1) if floor_z is None else float(floor_z)
        spec.worldbody.add_geom(
            name="render_floor",
            type=mujoco.mjtGeom.mjGEOM_PLANE,
            size=[3.0, 3.0, 0.05],
            pos=[0.0, 0.0, floor],
            material="render_floor",
            **no_collision,
        )
    site = mujoco.mj_name2id(probe, mujoco.mjtObj.mjOBJ_SITE, ee_site)
    chain = probe.site_bodyid[site]
    while probe.body_parentid[chain] != 0:
        chain = probe.body_parentid[chain]
    base = data.xpos[chain] if probe.body_jntnum[chain] else data.xpos[0]
    top = float(base[2])
    start = [float(base[0]), float(base[1]), min(floor, top - 0.02)]
    spec.worldbody.add_geom(
        name="render_base",
        type=mujoco.mjtGeom.mjGEOM_CYLINDER,
        fromto=[*start, float(base[0]), float(base[1]), top],
        size=[PEDESTAL_RADIUS, 0.0, 0.0],
        rgba=[0.30, 0.31, 0.34, 1.0],
        **no_collision,
    )
    body = spec.body(mujoco.mj_id2name(probe, mujoco.mjtObj.mjOBJ_BODY, probe.site_bodyid[site]))
    body.add_geom(
        name="render_ee",
        type=mujoco.mjtGeom.mjGEOM_SPHERE,
        size=[0.045, 0.0, 0.0],
        pos=list(probe.site_pos[site]),
        rgba=list(EE_COLOUR),
        **no_collision,
    )
    for k, T in enumerate(goals):
        p = np.asarray(T, dtype=float)[:3, 3]
        for axis, rgba in enumerate(((0.9, 0.1, 0.1, 1), (0.1, 0.7, 0.1, 1), (0.1, 0.2, 0.9, 1))):
            tip = p + GOAL_AXIS_LENGTH * np.asarray(T, dtype=float)[:3, axis]
            spec.worldbody.add_geom(
                name=f"render_goal{k + 1}_{'xyz'[axis]}",
                type=mujoco.mjtGeom.mjGEOM_CAPSULE,
                fromto=[*p.tolist(), *tip.tolist()],
                size=[0.01, 0.0, 0.0],
                rgba=list(rgba),
                **no_collision,
            )
    for k, obstacle in enumerate(o for o in obstacles if not isinstance(o, str)):
        spec.worldbody.add_geom(
            name=f"render_obstacle{k + 1}",
            rgba=[0.55, 0.57, 0.60, 0.8],
            **obstacle.geom(),
            **no_collision,
        )
    for name in translucent:
        geom = spec.geom(name)
        if geom is not None:
            geom.rgba[3] = 0.45
    return spec.compile()


class RenderUnavailable(SclerpQPError):
    """No OpenGL context for offscreen rendering, or no display for the viewer."""


class Camera:
    """A free camera looking at ``lookat`` (world, m) from ``distance`` m, angles in degrees."""

    def __init__(
        self,
        lookat: Sequence[float] = (0.25, 0.4, 0.1),
        distance: float = 2.6,
        azimuth: float = 150.0,
        elevation: float = -25.0,
    ) -> None:
        self.lookat, self.distance = np.asarray(lookat, dtype=float), float(distance)
        self.azimuth, self.elevation = float(azimuth), float(elevation)

    @classmethod
    def framing(cls, points: NDArray, azimuth: float = 150.0, elevation: float = -25.0) -> Camera:
        """A camera that looks at the middle of ``points`` (k, 3) and sees all of them."""
        points = np.atleast_2d(np.asarray(points, dtype=float))
        lo, hi = points.min(axis=0), points.max(axis=0)
        size = max(float(np.linalg.norm(hi - lo)), 0.3)
        return cls((lo + hi) / 2.0, 1.6 * size + 0.4, azimuth, elevation)

    def mjv(self) -> mujoco.MjvCamera:
        """The camera as MuJoCo's ``MjvCamera``."""
        cam = mujoco.MjvCamera()
        cam.type = mujoco.mjtCamera.mjCAMERA_FREE
        cam.lookat[:] = self.lookat
        cam.distance, cam.azimuth, cam.elevation = self.distance, self.azimuth, self.elevation
        return cam


def offscreen_renderer(
    model: mujoco.MjModel, width: int = WIDTH, height: int = HEIGHT
) -> mujoco.Renderer:
    """A ``mujoco.Renderer``, or :class:`RenderUnavailable` with the reason and the fix.

    The image size is clipped to the model's offscreen buffer (``visual.global.offwidth``).
    """
    width = min(width, int(model.vis.global_.offwidth))
    height = min(height, int(model.vis.global_.offheight))
    try:
        return mujoco.Renderer(model, height=height, width=width)
    except Exception as exc:  # MuJoCo raises several types here (FatalError, ImportError, ...).
        backend = os.environ.get("MUJOCO_GL", "unset")
        raise RenderUnavailable(
            f"offscreen rendering is not available (MUJOCO_GL={backend}): "
            f"{str(exc).splitlines()[0] if str(exc) else type(exc).__name__}; on a machine "
            "without a display run with MUJOCO_GL=egl (or MUJOCO_GL=osmesa)"
        ) from exc


def render_frames(
    model: mujoco.MjModel,
    qpos: NDArray,
    camera: Camera | None = None,
    width: int = WIDTH,
    height: int = HEIGHT,
    shadows: bool = True,
) -> list[NDArray[np.uint8]]:
    """Render one RGB image (height, width, 3) per row of ``qpos`` (N, model.nq).

    Shadows cost most of the time under software OpenGL (about 0.2 s a frame against 0.04 s);
    ``shadows=False`` leaves them out. The headlight is brightened while rendering (a scene lit
    from above leaves vertical faces, such as a door, dark) and restored afterwards.

    Raises:
        RenderUnavailable: If no OpenGL context can be made.
    """
    cam = (camera or Camera()).mjv()
    data = mujoco.MjData(model)
    renderer = offscreen_renderer(model, width, height)
    renderer.scene.flags[mujoco.mjtRndFlag.mjRND_SHADOW] = shadows
    light = model.vis.headlight
    saved = light.ambient.copy(), light.diffuse.copy()
    light.ambient[:], light.diffuse[:] = 0.35, 0.6
    try:
        frames = []
        for row in np.atleast_2d(qpos):
            data.qpos[:] = row
            mujoco.mj_forward(model, data)
            renderer.update_scene(data, camera=cam)
            frames.append(renderer.render().copy())
        return frames
    finally:
        light.ambient[:], light.diffuse[:] = saved
        renderer.close()


def save_png(image: NDArray[np.uint8], path: str | Path) -> Path:
    """Write an RGB image as a PNG."""
    path = Path(path)
    with atomic_path(path) as temp:
        Image.fromarray(image).save(temp, format="PNG")
    return path


def save_gif(frames: Sequence[NDArray[np.uint8]], path: str | Path, seconds: float) -> Path:
    """Write ``frames`` as an animated GIF lasting ``seconds``, looping forever."""
    path = Path(path)
    images = [Image.fromarray(f).quantize(colors=128, dither=Image.Dither.NONE) for f in frames]
    duration = max(int(1000 * seconds / max(len(images), 1)), 20)
    with atomic_path(path) as temp:
        images[0].save(
            temp, format="GIF", save_all=True, append_images=images[1:], duration=duration, loop=0
        )
    return path


def subsample(n_rows: int, n_frames: int = GIF_FRAMES) -> NDArray[np.int64]:
    """At most ``n_frames`` row indices spread evenly over ``n_rows``, first and last included."""
    return np.unique(np.linspace(0, n_rows - 1, min(n_rows, n_frames)).round().astype(int))


def render_motion(
    model: mujoco.MjModel,
    qpos: NDArray,
    keys: Sequence[int],
    labels: Sequence[str],
    folder: str | Path,
    camera: Camera | None = None,
    frame_seconds: float | None = None,
    stills: NDArray | None = None,
) -> list[Path]:
    """Write key frames ``folder/frame_<k>_<label>.png`` and ``folder/motion.gif``.

    Args:
        model: The MuJoCo model (the arm, or the arm in a scene).
        qpos: (N, model.nq) rows of the motion.
        keys: Row indices of the key frames.
        labels: One label per key frame (used in the file names).
        folder: Output folder.
        camera: The camera (default: :class:`Camera`).
        frame_seconds: None: ``qpos`` are path rows, shown evenly over :data:`GIF_SECONDS`
            (at most :data:`GIF_FRAMES` of them). Else ``qpos`` are samples of a timed motion
            every ``frame_seconds`` (a multiple of 0.01 s), all shown, so the GIF plays at the
            motion's real speed.
        stills: The key frames' rows (default ``qpos[keys]``), e.g. the path's exact rows where
            ``qpos`` are timed samples.

    Raises:
        RenderUnavailable: If no OpenGL context can be made.
    """
    folder = Path(folder)
    key_rows = qpos[list(keys)] if stills is None else stills
    stills = render_frames(model, key_rows, camera)
    files = [
        save_png(image, folder / f"frame_{k}_{label}.png")
        for k, (label, image) in enumerate(zip(labels, stills, strict=True))
    ]
    if frame_seconds is None:
        rows, seconds = qpos[subsample(len(qpos))], GIF_SECONDS
    else:
        rows, seconds = qpos, frame_seconds * len(qpos)
    frames = render_frames(model, rows, camera, GIF_WIDTH, GIF_HEIGHT, False)
    files.append(save_gif(frames, folder / "motion.gif", seconds))
    return files


def view(model: mujoco.MjModel, qpos: NDArray, seconds: float = 6.0) -> None:
    """Play the rows ``qpos`` (N, model.nq) in MuJoCo's interactive viewer, looping, each pass
    lasting ``seconds`` (the CLI passes timed samples and their duration: real speed).

    Raises:
        RenderUnavailable: If there is no display to open a window on.
    """
    if os.name == "posix" and not (os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY")):
        raise RenderUnavailable("the viewer needs a display (DISPLAY is not set); use --render")
    import time

    import mujoco.viewer

    data = mujoco.MjData(model)
    rows = np.atleast_2d(qpos)
    dt = seconds / max(len(rows), 1)
    try:
        with mujoco.viewer.launch_passive(model, data) as handle:
            while handle.is_running():
                for row in rows:
                    if not handle.is_running():
                        break
                    data.qpos[:] = row
                    mujoco.mj_forward(model, data)
                    handle.sync()
                    time.sleep(dt)
    except Exception as exc:  # GLFW errors come as RuntimeError or mujoco.FatalError.
        raise RenderUnavailable(f"the viewer could not open a window: {exc}") from exc


def robot_qpos(robot, paths: Sequence) -> NDArray[np.float64]:
    """The model's ``qpos`` for every row of ``paths`` (plans or (N, n) arrays, one after the
    other): ``model.qpos0`` with the robot's joints set, a scene's other joints at rest."""
    q = np.vstack([p if isinstance(p, np.ndarray) else p.q for p in paths])
    qpos = np.tile(robot.model.qpos0, (len(q), 1))
    qpos[:, robot.qpos_adr] = q
    return qpos
