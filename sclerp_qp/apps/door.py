"""The door-opening task of the seed paper, and a physically consistent hinged-door variant.

Three moves from the neutral configuration ``q = 0`` (home pose ``gst0``), each starting where the
last ended: ``approach`` (to the handle), ``twist`` (turn the knob a quarter turn about the
approach axis) and ``open`` (pull the door open).

:func:`seed_task` gives the seed's poses exactly. Its ``g_open`` keeps the hand's orientation fixed
and its position lies on no circle about a hinge through the handle, so no real door allows it.
:func:`hinge_task` reads the door of ``scenes/baxter_door.xml`` instead: the goals are the
handle's pose after the knob turns and after the leaf turns by ``door_angle`` about its vertical
hinge, so the hand turns with the door and the ``open`` move's screw is a pure rotation about the
hinge axis. :class:`~sclerp_qp.apps.door_scene.DoorScene` plays a path back in that scene with
the leaf and knob angles fitted to each row and measures how far the hand is from the handle.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from contextlib import AbstractContextManager, nullcontext
from dataclasses import dataclass, field
from pathlib import Path
from typing import NamedTuple

import mujoco
import numpy as np
from numpy.typing import NDArray

from ..errors import InvalidInputError, UnknownChoiceError
from ..planning.result import PlanResult
from ..robot import bundled as robots
from ..robot.bundled import BAXTER
from .door_scene import DoorScene, HandleGap, default_scene, door_qpos, pose
from .folder import prepare_out_dir
from .output import MoveSummary, format_table
from .pipeline import RenderStep, TimingOptions, describe_goals, plan_methods, write_outputs
from .render import GIF_FRAME_SECONDS, render_motion, scene_model
from .timed import TimedMove, timeline

L_REACH = BAXTER.reach
"""The seed's L = l2 + l3 + l5 + l8 (m): the hand's horizontal reach at the home pose."""
HAND_HEIGHT = BAXTER.wrist_height
"""The seed's l1 - l4 - l6 (m): the hand's height at the home pose, and the handle's."""

SEED_DOOR_ANGLE = math.radians(22.5)
"""The seed's door angle (its text also says pi/4; its g_open matches neither exactly)."""
SEED_KNOB_ANGLE = math.pi / 2
"""The seed's knob turn (rad) on ``knob_hinge``, whose axis is the door normal pointing at the
robot (-y): it turns the hand by -90 degrees about its approach axis (y), to the seed's g_twist."""

MOVES = ("approach", "twist", "open")
TASKS = ("seed", "hinge")
METHODS = ("pinv", "qp")


class Move(NamedTuple):
    """One move of a task: a name and the end-effector goal pose ``T_world_ee`` (4x4, metres)."""

    name: str
    T_goal: NDArray[np.float64]


@dataclass(frozen=True)
class DoorTask:
    """The door task as data.

    Attributes:
        name: ``"seed"`` or ``"hinge"``.
        moves: The moves in order, each starting where the last ended.
        q_start: The start configuration (the neutral one, all zeros).
        door_angle: The leaf's final angle about its hinge (rad).
        knob_angle: The knob's turn on ``knob_hinge`` (rad).
    """

    name: str
    moves: tuple[Move, ...]
    q_start: NDArray[np.float64] = field(default_factory=lambda: np.zeros(7))
    door_angle: float = SEED_DOOR_ANGLE
    knob_angle: float = SEED_KNOB_ANGLE

    @property
    def move_names(self) -> tuple[str, ...]:
        """The names of the moves."""
        return tuple(m.name for m in self.moves)

    @property
    def goals(self) -> tuple[NDArray[np.float64], ...]:
        """The goal poses of the moves."""
        return tuple(m.T_goal for m in self.moves)


def home_pose() -> NDArray[np.float64]:
    """The seed's ``gst0``: R = Rz(-pi/4), p = (L c, L c, l1 - l4 - l6) with c = cos(pi/4)."""
    c = math.cos(math.pi / 4)
    R = np.array([[c, c, 0.0], [-c, c, 0.0], [0.0, 0.0, 1.0]])
    return pose(R, (L_REACH * c, L_REACH * c, HAND_HEIGHT))


def seed_task() -> DoorTask:
    """The seed paper's three goals, exactly as it gives them (converted to metres).

    ``g_handle``: R = I, p = (0, L - 0.3, l1 - l4 - l6); ``g_twist``: R = Ry(-pi/2), same p;
    ``g_open``: R as ``g_twist``, p = ((L - 0.4) cos 3pi/8, (L - 0.4) sin 3pi/8, l1 - l4 - l6).
    """
    R_twist = np.array([[0.0, 0.0, -1.0], [0.0, 1.0, 0.0], [1.0, 0.0, 0.0]])
    p_handle = (0.0, L_REACH - 0.3, HAND_HEIGHT)
    r_open = L_REACH - 0.4
    p_open = (r_open * math.cos(3 * math.pi / 8), r_open * math.sin(3 * math.pi / 8), HAND_HEIGHT)
    return DoorTask(
        name="seed",
        moves=(
            Move("approach", pose(np.eye(3), p_handle)),
            Move("twist", pose(R_twist, p_handle)),
            Move("open", pose(R_twist, p_open)),
        ),
    )


def hinge_task(
    door_angle: float = SEED_DOOR_ANGLE,
    knob_angle: float = SEED_KNOB_ANGLE,
    scene: DoorScene | None = None,
) -> DoorTask:
    """The physically consistent door: the goals are the handle's poses on the hinged leaf.

    ``approach`` ends at the handle (door closed), ``twist`` at the handle after the knob turns by
    ``knob_angle`` about the door normal, ``open`` at that pose after the leaf turns by
    ``door_angle`` about its hinge: ``T_open = Rot(a, door_angle) T_twist`` about the hinge axis
    ``a``. The ScLERP between ``T_twist`` and ``T_open`` is therefore a pure rotation about the
    hinge (screw axis = hinge axis, no translation along it): the hand travels on the door's arc.

    Args:
        door_angle: The leaf's final angle (rad; the seed's 22.5 degrees by default).
        knob_angle: The knob's turn on ``knob_hinge`` (rad; the seed's 90 degrees).
        scene: The door scene (default: ``scenes/baxter_door.xml`` with the Baxter arm).

    Raises:
        InvalidInputError: If ``door_angle`` is not finite or outside the hinge's range.
    """
    scene = scene or default_scene()
    if not math.isfinite(door_angle) or not math.isfinite(knob_angle):
        raise InvalidInputError("door_angle and knob_angle must be finite numbers")
    span = scene.door_range
    if span is not None and not span[0] <= door_angle <= span[1]:
        lo, hi = (math.degrees(v) for v in span)
        raise InvalidInputError(
            f"door angle {math.degrees(door_angle):g} deg is outside the hinge's range "
            f"[{lo:g}, {hi:g}] deg"
        )
    return DoorTask(
        name="hinge",
        moves=(
            Move("approach", scene.handle_pose(0.0, 0.0)),
            Move("twist", scene.handle_pose(0.0, knob_angle)),
            Move("open", scene.handle_pose(door_angle, knob_angle)),
        ),
        door_angle=door_angle,
        knob_angle=knob_angle,
    )


def get_task(name: str, door_angle: float = SEED_DOOR_ANGLE) -> DoorTask:
    """The task called ``name`` (``"seed"`` or ``"hinge"``)."""
    if name == "seed":
        return seed_task()
    if name == "hinge":
        return hinge_task(door_angle)
    raise UnknownChoiceError("door task", name, TASKS)


@dataclass(frozen=True)
class DoorReport:
    """What :func:`run_door` planned, wrote and measured.

    Attributes:
        task: The task that was planned.
        out_dir: The output folder.
        results: For each method, one :class:`PlanResult` per move.
        summaries: The table's rows (method x move).
        gaps: The hand-to-handle gap of each ``(method, move)`` of the ``twist`` and ``open``
            moves, the door fitted to each row in the MuJoCo scene.
        files: Every file written.
        render_note: Why there are no renders (empty when they were made or not asked for).
        timed: For each method, each move's timed trajectory (each move from rest to rest: the
            hand holds the handle between them).
    """

    task: DoorTask
    out_dir: Path
    results: dict[str, tuple[PlanResult, ...]]
    summaries: tuple[MoveSummary, ...]
    gaps: dict[tuple[str, str], HandleGap]
    files: tuple[Path, ...]
    render_note: str = ""
    timed: dict[str, tuple[TimedMove, ...]] = field(default_factory=dict)

    def max_gap(self, method: str = "qp") -> float:
        """The largest hand-to-handle distance (m) of ``method`` over the twist and open moves."""
        return max(g.position for (m, _), g in self.gaps.items() if m == method)

    def table(self) -> str:
        """The results table: method x move, with the hand-to-handle gap."""
        return format_table(self.summaries, {k: g.position for k, g in self.gaps.items()})


def run_door(
    out_dir: str | Path = "out/door",
    methods: Sequence[str] = METHODS,
    task: DoorTask | str = "seed",
    *,
    render: bool = False,
    force: bool = False,
    progress: Callable[[str], AbstractContextManager[object]] | None = None,
    dt: float = 0.01,
    velocity_scale: float = 1.0,
    acceleration_scale: float = 1.0,
    **options: object,
) -> DoorReport:
    """Plan the door task with each method from ``q = 0``, write every output, measure the gap.

    Writes ``DIR/<method>/<move>.csv``, ``DIR/<method>/path.png`` and ``joints.png``, the timed
    trajectory of each move (:func:`sclerp_qp.time_parameterize`, from rest to rest) as
    ``DIR/<method>/<move>_timed.csv`` sampled every ``dt`` and ``DIR/<method>/joints_timed.png``,
    ``DIR/comparison.png`` (two methods), ``DIR/summary.json`` and, with ``render``, MuJoCo
    images ``DIR/<method>/frame_<k>_<move>.png`` and ``DIR/<method>/motion.gif`` of the door
    scene (at the trajectory's real speed). The door's leaf and knob follow the hand (fitted to
    each row) in the renders and in the hand-to-handle gap.

    Args:
        out_dir: The output folder (see :func:`sclerp_qp.apps.folder.prepare_out_dir`).
        methods: ``"pinv"`` and/or ``"qp"``.
        task: A :class:`DoorTask`, or ``"seed"`` / ``"hinge"``.
        render: Also write MuJoCo renders (skipped, with a note, where no OpenGL is available).
        force: Write into a non-empty folder that holds no earlier sclerp-qp output.
        progress: Called with a short message for each slow step; the step runs inside the
            context manager it returns (the CLI shows the elapsed time on stderr). Where the
            context manager yields a callable, the planning passes it the planner's
            :class:`~sclerp_qp.planning.options.Progress` (``plan_sequence(..., progress=...)``).
        dt: Sampling step of the timed CSVs (s).
        velocity_scale: Fraction of the velocity limits the trajectories use, in (0, 1].
        acceleration_scale: Fraction of the acceleration limits, in (0, 1].
        **options: Passed to :func:`sclerp_qp.plan_sequence`.

    Raises:
        UnknownChoiceError: For an unknown method or task.
        OutputFolderError: If the folder cannot be written (see ``prepare_out_dir``).
    """
    timing = TimingOptions(dt, velocity_scale, acceleration_scale, through=False)
    methods = tuple(dict.fromkeys(methods))
    for method in methods:
        if method not in METHODS:
            raise UnknownChoiceError("method", method, METHODS)
    robot = robots.baxter()
    scene = default_scene(robot)
    if isinstance(task, str):
        task = hinge_task(scene=scene) if task == "hinge" else get_task(task)
    out = prepare_out_dir(out_dir, force)

    def stage(message: str, bar: bool = False) -> AbstractContextManager[object]:
        return progress(message) if progress is not None else nullcontext()

    results = plan_methods(
        robot,
        task.q_start,
        task.goals,
        methods,
        lambda method: (
            f"planning the {task.name} door task with {method} ({len(task.moves)} moves)"
        ),
        stage,
        **options,
    )
    gaps = {
        (method, move): scene.handle_gap(plan.q)
        for method, plans in results.items()
        for move, plan in zip(task.move_names, plans, strict=True)
        if move != "approach"
    }
    written = write_outputs(
        out,
        robot,
        task.move_names,
        results,
        timing,
        title=f"{task.name} door task",
        stage=stage,
        render=RenderStep(
            "rendering the door scene",
            lambda results, timed, out: render_door(scene, task, results, out, timed),
        )
        if render
        else None,
        summary={
            "task": task.name,
            "robot": "baxter",
            "joints": list(robot.names),
            "door_angle_deg": math.degrees(task.door_angle),
            "knob_angle_deg": math.degrees(task.knob_angle),
            "goals": describe_goals(task.move_names, task.goals, 9),
            "handle_gap": {
                f"{method}/{move}": {
                    "max_position_m": g.position,
                    "max_orientation_rad": g.orientation,
                    "worst_row": g.row,
                    "final_door_angle_deg": math.degrees(g.door_angle),
                    "final_knob_angle_deg": math.degrees(g.knob_angle),
                }
                for (method, move), g in gaps.items()
            },
        },
    )
    return DoorReport(
        task,
        out,
        results,
        written.summaries,
        gaps,
        written.files,
        written.render_note,
        written.timed,
    )


def render_door(
    scene: DoorScene,
    task: DoorTask,
    results: dict[str, tuple[PlanResult, ...]],
    out_dir: Path,
    timed: dict[str, tuple[TimedMove, ...]] | None = None,
) -> list[Path]:
    """Write MuJoCo key frames (the start and the end of each move) and a GIF for each method.

    With ``timed`` the GIF shows the timed trajectories at their real speed (frames every
    :data:`GIF_FRAME_SECONDS`), else the rows evenly.

    Raises:
        RenderUnavailable: If no OpenGL context can be made.
    """
    files = []
    labels = ["start", *task.move_names]
    # The seed's poses put the hand into the leaf: drawn translucent, the hand stays in view.
    spec = mujoco.MjSpec.from_file(str(scene.path))
    model = scene_model(spec, scene.ee_site, task.goals, translucent=("door_leaf",))
    for method, plans in results.items():
        moves = [m for m, p in zip(task.move_names, plans, strict=True) for _ in p.q]
        rows = door_qpos(scene, moves, np.vstack([p.q for p in plans]))
        keys = [0, *(np.cumsum([p.rows for p in plans]) - 1).tolist()]
        if timed and method in timed:
            t, q, _, _, move, starts = timeline(timed[method], GIF_FRAME_SECONDS)
            qpos = door_qpos(scene, [task.move_names[k] for k in move], q)
            ends = [int(np.argmin(np.abs(t - s))) for s in starts[1:]] + [len(t) - 1]
            files += render_motion(
                model,
                qpos,
                [0, *ends],
                labels,
                out_dir / method,
                frame_seconds=GIF_FRAME_SECONDS,
                stills=rows[keys],
            )
            continue
        files += render_motion(model, rows, keys, labels, out_dir / method)
    return files
