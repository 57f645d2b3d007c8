"""The ``sclerp-qp`` command.

Every subcommand turns the package's input errors into one line on stderr and exit code 2; a run
whose ``qp`` moves (or the moves of the one method asked for) did not all succeed exits with 1,
naming them on stderr. Slow steps report their progress on stderr (a tqdm bar on a terminal),
results go to stdout.
"""

from __future__ import annotations

import argparse
import dataclasses
import math
import sys
import threading
import time
from collections.abc import Callable, Iterator, Sequence
from contextlib import contextmanager
from pathlib import Path
from typing import TYPE_CHECKING, NoReturn

import mujoco
import numpy as np
from numpy.typing import NDArray

from .. import __version__
from ..errors import (
    InvalidInputError,
    InvalidQuaternionError,
    SclerpQPError,
    UnknownChoiceError,
)
from ..robot.files import MODEL_FILES, load_robot

if TYPE_CHECKING:
    from ..planning.options import Progress

__all__ = ["build_parser", "load_robot", "main", "parse_goal", "parse_obstacle", "parse_start"]

QUATERNION_TOLERANCE = 1e-3
"""A goal quaternion whose norm is within this of 1 is normalised; any other is refused."""

OUT = "out"
"""Where the commands write by default: a folder the repository ignores, so that a run leaves the
checkout clean (``results/`` holds the committed outputs, written with ``--out results/...``)."""

FOLDER_POLICY = (
    "An existing folder is written into if it is empty, holds an earlier sclerp-qp output or "
    "what an interrupted run left; any other non-empty folder is refused unless --force is "
    "given. Files are written atomically and summary.json last; of other files only those the "
    "earlier summary.json listed and this run did not rewrite are deleted."
)


class _Parser(argparse.ArgumentParser):
    """An argument parser whose errors are one line on stderr and exit code 2."""

    def error(self, message: str) -> NoReturn:
        self.exit(2, f"{self.prog}: error: {message} (see {self.prog} --help)\n")


@contextmanager
def stage(message: str, bar: bool = False) -> Iterator[Callable[[Progress], None] | None]:
    """Show ``message`` on stderr while the block runs, then the time it took.

    On a terminal the elapsed time ticks every half second; otherwise one line before and one
    after. With ``bar`` on a terminal a tqdm progress bar is shown instead and the block gets a
    callback to feed it (``PlanOptions.progress``); elsewhere it gets None.
    """
    if bar:
        from tqdm import tqdm

        meter = tqdm(
            total=100,
            desc=f"  {message}",
            file=sys.stderr,
            disable=None,  # only on a terminal: tests and pipes stay clean
            bar_format="{desc}: {percentage:3.0f}%|{bar}| {elapsed}{postfix}",
            leave=True,
        )
        if not meter.disable:

            def report(progress: Progress) -> None:
                meter.n = round(100.0 * min(max(progress.fraction, 0.0), 1.0), 1)
                meter.set_postfix_str(progress.stage, refresh=False)
                meter.update(0)

            with meter:
                yield report
            return
        meter.close()
    t0 = time.perf_counter()
    tty = sys.stderr.isatty()
    done = threading.Event()

    def tick() -> None:
        while not done.wait(0.5):
            print(f"\r  {message} ... {time.perf_counter() - t0:.1f} s", end="", file=sys.stderr)

    print(f"  {message} ...", end="" if tty else "\n", file=sys.stderr, flush=True)
    ticker = threading.Thread(target=tick, daemon=True) if tty else None
    if ticker:
        ticker.start()
    try:
        yield None
    finally:
        done.set()
        if ticker:
            ticker.join()
        seconds = time.perf_counter() - t0
        lead = f"\r  {message} ... " if tty else "  "
        print(f"{lead}done in {seconds:.1f} s", file=sys.stderr, flush=True)


def _note(message: str) -> None:
    print(f"sclerp-qp: {message}", file=sys.stderr)


# --- parsing command-line values ---------------------------------------------------------------


def _numbers(text: str, what: str) -> NDArray[np.float64]:
    parts = [p for p in text.replace(",", " ").split() if p]
    try:
        values = np.array([float(p) for p in parts])
    except ValueError:
        raise InvalidInputError(f"{what} must be comma-separated numbers, got {text!r}") from None
    if not np.all(np.isfinite(values)):
        raise InvalidInputError(f"{what} contains NaN or inf: {text!r}")
    return values


def parse_goal(text: str, index: int = 1) -> NDArray[np.float64]:
    """A goal ``x,y,z,qw,qx,qy,qz`` (metres; scalar-first quaternion) as a 4x4 pose.

    A quaternion whose norm is within :data:`QUATERNION_TOLERANCE` of 1 is normalised; any other
    is refused (a typo is likelier than a meant scale).

    Raises:
        InvalidInputError: If there are not 7 numbers.
        InvalidQuaternionError: If the quaternion is not unit.
    """
    values = _numbers(text, f"--goal {index}")
    if values.shape != (7,):
        raise InvalidInputError(
            f"--goal {index} must be 7 numbers x,y,z,qw,qx,qy,qz, got {len(values)}: {text!r}"
        )
    quat = values[3:]
    norm = float(np.linalg.norm(quat))
    if abs(norm - 1.0) > QUATERNION_TOLERANCE:
        raise InvalidQuaternionError(
            f"--goal {index}: quaternion (qw, qx, qy, qz) = {tuple(quat.tolist())} has norm "
            f"{norm:.6g}; give a unit quaternion (norm 1 within {QUATERNION_TOLERANCE:g})"
        )
    R = np.empty(9)
    mujoco.mju_quat2Mat(R, quat / norm)
    T = np.eye(4)
    T[:3, :3] = R.reshape(3, 3)
    T[:3, 3] = values[:3]
    return T


_OBSTACLE_FORMS = {
    "sphere": ("x,y,z,r", 4),
    "box": ("x,y,z,hx,hy,hz", 6),
    "capsule": ("x0,y0,z0,x1,y1,z1,r", 7),
}


def parse_obstacle(text: str, index: int = 1):
    """An obstacle ``sphere:x,y,z,r``, ``box:x,y,z,hx,hy,hz`` or ``capsule:x0,..,z1,r`` (m).

    Raises:
        UnknownChoiceError: For a kind other than sphere, box, capsule.
        InvalidInputError: For the wrong count of numbers.
        InvalidObstacleError: For a non-positive size.
    """
    from ..robot.obstacles import Box, Capsule, Sphere

    kind, _, numbers = text.partition(":")
    kind = kind.strip().lower()
    if kind not in _OBSTACLE_FORMS:
        raise UnknownChoiceError(f"--obstacle {index} kind", kind, _OBSTACLE_FORMS)
    form, count = _OBSTACLE_FORMS[kind]
    v = _numbers(numbers, f"--obstacle {index}")
    if v.shape != (count,):
        raise InvalidInputError(
            f"--obstacle {index} must be {kind}:{form} ({count} numbers), got {len(v)}: {text!r}"
        )
    name = f"obstacle{index}"
    if kind == "sphere":
        return Sphere(v[:3], v[3], name=name)
    if kind == "box":
        return Box(v[:3], v[3:], name=name)
    return Capsule(v[:3], v[3:6], v[6], name=name)


def parse_start(text: str, n: int) -> NDArray[np.float64]:
    """The start configuration ``q1,q2,...`` (rad or m) of an ``n``-joint robot."""
    q = _numbers(text, "--start")
    if q.shape != (n,):
        raise InvalidInputError(f"--start must have {n} joint values for this robot, got {len(q)}")
    return q


def _methods(choice: str) -> tuple[str, ...]:
    return ("pinv", "qp") if choice == "both" else (choice,)


# --- subcommands -------------------------------------------------------------------------------


def _door(args: argparse.Namespace) -> int:
    from .door import SEED_DOOR_ANGLE, default_scene, door_qpos, hinge_task, run_door, seed_task

    if args.door_angle is not None and args.task != "hinge":
        raise InvalidInputError("--door-angle applies to --task hinge (the seed's angle is fixed)")
    if args.task == "hinge":
        angle = SEED_DOOR_ANGLE if args.door_angle is None else math.radians(args.door_angle)
        task = hinge_task(angle)
    else:
        task = seed_task()
    options = _planner_options(args)
    report = run_door(
        args.out,
        _methods(args.method),
        task,
        render=args.render,
        force=args.force,
        progress=lambda message: stage(message, bar=message.startswith("planning")),
        **_timing_options(args),
        **options,
    )
    print(f"{task.name} door task: {', '.join(task.move_names)} from q = 0 (Baxter)")
    print(report.table())
    _timing_notes(report.summaries)
    gaps = {m: report.max_gap(m) for m in report.results}
    print(
        "largest hand-to-handle gap, door fitted to each row in MuJoCo: "
        + ", ".join(f"{m} {1e3 * g:.3f} mm" for m, g in gaps.items())
    )
    if report.render_note:
        _note(report.render_note)
    print(f"wrote {len(report.files)} files to {report.out_dir}")
    if args.view:
        from .render import RenderUnavailable, view

        method = "qp" if "qp" in report.results else next(iter(report.results))
        scene = default_scene()
        try:
            from .render import GIF_FRAME_SECONDS
            from .timed import timeline

            t, q, _, _, move, _ = timeline(report.timed[method], GIF_FRAME_SECONDS)
            frames = door_qpos(scene, [task.move_names[k] for k in move], q)
            view(scene.model, frames, seconds=float(t[-1]))
        except RenderUnavailable as exc:
            _note(f"--view: {exc}")
    return _exit_status(report.results, task.move_names)


def _plan(args: argparse.Namespace) -> int:
    from .output import format_table, prepare_out_dir
    from .pipeline import TimingOptions, describe_goals, plan_methods, write_outputs
    from .timed import timeline

    timing = TimingOptions(**_timing_options(args), through=True)
    planner = _planner_options(args)
    if Path(args.robot).suffix.lower() in MODEL_FILES and not args.ee:
        raise InvalidInputError(f"--ee SITE is required with the model file {args.robot!r}")
    robot = load_robot(args.robot, args.ee)
    q_start = parse_start(args.start, robot.n)
    goals = [parse_goal(g, i) for i, g in enumerate(args.goal, start=1)]
    obstacles = [parse_obstacle(o, i) for i, o in enumerate(args.obstacle or [], start=1)]
    if args.scene_obstacles:
        obstacles.append("scene")
    options = {"obstacles": tuple(obstacles), "clearance": args.clearance} if obstacles else {}
    options.update(planner)
    moves = tuple(f"goal{i}" for i in range(1, len(goals) + 1))
    out = prepare_out_dir(args.out, args.force)
    results = plan_methods(
        robot,
        q_start,
        goals,
        _methods(args.method),
        lambda method: f"planning {len(goals)} goal(s) with {method}",
        stage,
        **options,
    )
    written = write_outputs(
        out,
        robot,
        moves,
        results,
        timing,
        title=Path(args.robot).stem,
        obstacles=obstacles,
        stage=stage,
        render=_plan_render(robot, q_start, goals, obstacles, moves) if args.render else None,
        summary={
            "robot": args.robot,
            "joints": list(robot.names),
            "q_start": q_start.tolist(),
            "goals": describe_goals(moves, goals, 12),
            "obstacles": [_describe_obstacle(o) for o in obstacles],
            "clearance": args.clearance if obstacles else None,
        },
    )
    print(format_table(written.summaries))
    _timing_notes(written.summaries)
    if written.render_note:
        _note(written.render_note)
    print(f"wrote {len(written.files)} files to {out}")
    if args.view:
        from .render import RenderUnavailable, view

        try:
            from .render import GIF_FRAME_SECONDS

            t, q, *_ = timeline(next(iter(written.timed.values())), GIF_FRAME_SECONDS)
            view(robot.model, _robot_qpos(robot, [q]), seconds=float(t[-1]))
        except RenderUnavailable as exc:
            _note(f"--view: {exc}")
    return _exit_status(results, moves)


def _plan_render(robot, q_start, goals, obstacles, moves):
    """The renders of ``plan``: key frames and a GIF per method in the robot's own model."""
    from .pipeline import RenderStep
    from .plots import link_points
    from .render import GIF_FRAME_SECONDS, Camera, render_motion, scene_model
    from .timed import timeline

    def draw(results, timed, out: Path) -> list[Path]:
        model = scene_model(robot.spec, robot.ee_site, goals, obstacles=obstacles)
        seen = [link_points(robot, q_start), *(T[:3, 3] for T in goals)]
        seen += [p.poses[:, :3, 3] for plans in results.values() for p in plans]
        camera = Camera.framing(np.vstack(seen))
        files = []
        for method, plans in results.items():
            t, q, _, _, _, starts = timeline(timed[method], GIF_FRAME_SECONDS)
            ends = [int(np.argmin(np.abs(t - s))) for s in starts[1:]] + [len(t) - 1]
            rows = [0, *(np.cumsum([p.rows for p in plans]) - 1).tolist()]
            files += render_motion(
                model,
                _robot_qpos(robot, [q]),
                [0, *ends],
                ["start", *moves],
                out / method,
                camera,
                frame_seconds=GIF_FRAME_SECONDS,
                stills=_robot_qpos(robot, plans)[rows],
            )
        return files

    return RenderStep("rendering", draw)


def _describe_obstacle(obstacle) -> dict[str, object] | str:
    """An obstacle as JSON: its kind and fields (a scene geom name stays a string)."""
    if isinstance(obstacle, str):
        return obstacle
    return {"kind": type(obstacle).__name__.lower(), **dataclasses.asdict(obstacle)}


def _exit_status(results: dict, moves: Sequence[str]) -> int:
    """1 if a move of ``qp`` (or of the only method run) failed, saying which on stderr; else 0.

    ``pinv`` beside ``qp`` is the comparison: its failures are in the table, not the exit code.
    """
    method = "qp" if "qp" in results else next(iter(results))
    failed = [(move, r) for move, r in zip(moves, results[method], strict=True) if not r.success]
    for move, r in failed:
        _note(f"{method}/{move} failed ({r.status}): {r.message}")
    return 1 if failed else 0


PLANNER_FLAGS = {
    "max_step": "--max-step",
    "position_tolerance": "--position-tolerance",
    "orientation_tolerance": "--orientation-tolerance",
    "solver": "--solver",
    "repair": "--no-repair",
    "ik_samples": "--ik-samples",
    "seed": "--seed",
}
"""The PlanOptions fields the command line sets, and their options."""


def _planner_options(args: argparse.Namespace) -> dict[str, object]:
    """The PlanOptions fields given on the command line, validated before any planning."""
    from dataclasses import replace

    from ..planning.options import PlanOptions

    options = {name: getattr(args, name) for name in PLANNER_FLAGS}
    options = {k: v for k, v in options.items() if v is not None}
    try:
        replace(PlanOptions(), **options).validated()
    except InvalidInputError as exc:
        text = str(exc)
        flag = next((PLANNER_FLAGS[n] for n in options if text.startswith(n)), None)
        if flag is None and "solver" in options and "solver" in text:
            flag = "--solver"
        if flag is None:
            raise
        raise InvalidInputError(f"{flag}: {text}") from None
    return options


def _timing_options(args: argparse.Namespace) -> dict[str, float]:
    return {
        "dt": args.dt,
        "velocity_scale": args.velocity_scale,
        "acceleration_scale": args.acceleration_scale,
    }


def _timing_notes(summaries) -> None:
    for s in summaries:
        if s.timing_warning:
            _note(f"timed {s.method}/{s.move}: {s.timing_warning}")


def _robot_qpos(robot, plans) -> NDArray[np.float64]:
    q = np.vstack([p if isinstance(p, np.ndarray) else p.q for p in plans])
    qpos = np.tile(robot.model.qpos0, (len(q), 1))
    qpos[:, robot.qpos_adr] = q
    return qpos


def _bench_screw(args: argparse.Namespace) -> int:
    from .bench import screw

    screw.run(out_dir=args.out, quick=args.quick)
    return 0


def _bench_plan(args: argparse.Namespace) -> int:
    from .bench import plan

    backend = args.backend or ("serial" if args.workers == 1 else "process")
    plan.run(
        out_dir=args.out,
        cases=args.cases,
        quick=args.quick,
        workers=args.workers,
        backend=backend,
        address=args.address,
    )
    return 0


def _bench_batch(args: argparse.Namespace) -> int:
    from .bench import batch

    batch.run(out_dir=args.out, cases=args.cases, quick=args.quick)
    return 0


def _bench_timing(args: argparse.Namespace) -> int:
    from .bench import timing

    timing.run(out_dir=args.out, cases=args.cases, quick=args.quick)
    return 0


def _bench_step(args: argparse.Namespace) -> int:
    from .bench import step

    step.run(out_dir=args.out, quick=args.quick)
    return 0


def _bench_obstacles(args: argparse.Namespace) -> int:
    from .bench import obstacles

    obstacles.run(out_dir=args.out, cases=args.cases, quick=args.quick)
    return 0


def _bench_bound(args: argparse.Namespace) -> int:
    from .bench import bound

    bound.run(out_dir=args.out, cases=args.cases, quick=args.quick)
    return 0


def _bench_reach(args: argparse.Namespace) -> int:
    from .bench import reach

    reach.run(out_dir=args.out, cases=args.cases, quick=args.quick)
    return 0


def _add_output_options(p: argparse.ArgumentParser, default: str) -> None:
    p.add_argument(
        "--out", default=default, metavar="DIR", help=f"output folder (default: {default})"
    )
    p.add_argument(
        "--method",
        choices=("qp", "pinv", "both"),
        default="both",
        help="step solver: the QP with hard joint limits, the seed's pseudo-inverse, or both "
        "(default: both)",
    )
    p.add_argument(
        "--render",
        action="store_true",
        help="also write MuJoCo images at key frames and a GIF per method (needs OpenGL; "
        "without a display run with MUJOCO_GL=egl); skipped with a message where unavailable",
    )
    p.add_argument(
        "--view", action="store_true", help="play the motion in MuJoCo's viewer (needs a display)"
    )
    p.add_argument(
        "--force", action="store_true", help="write into a non-empty folder of other files"
    )
    p.add_argument(
        "--dt",
        type=float,
        default=0.01,
        metavar="S",
        help="sampling step of the timed trajectories DIR/<method>/<move>_timed.csv "
        "(s, default 0.01)",
    )
    p.add_argument(
        "--velocity-scale",
        type=float,
        default=1.0,
        metavar="F",
        help="fraction of the joint velocity limits the trajectories use, in (0, 1] (default 1)",
    )
    p.add_argument(
        "--acceleration-scale",
        type=float,
        default=1.0,
        metavar="F",
        help="fraction of the joint acceleration limits, in (0, 1] (default 1)",
    )


def _positive_int(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"must be a positive integer, got {text!r}") from None
    if value < 1:
        raise argparse.ArgumentTypeError(f"must be >= 1, got {value}")
    return value


def _add_batch_options(p: argparse.ArgumentParser) -> None:
    p.add_argument(
        "--workers",
        type=_positive_int,
        default=1,
        metavar="N",
        help="cases planned at once (default: 1, in this process)",
    )
    p.add_argument(
        "--backend",
        choices=("process", "ray"),
        help="where the workers run: the standard library's process pool, or Ray (the extra "
        "sclerp_qp[ray]; a local Ray unless --address joins a cluster); default: process when "
        "--workers > 1",
    )
    p.add_argument(
        "--address", metavar="ADDR", help="the Ray cluster to join, e.g. auto (--backend ray)"
    )


def _non_negative_number(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        value = math.nan
    if not (math.isfinite(value) and value >= 0.0):
        raise argparse.ArgumentTypeError(f"must be a number >= 0, got {text!r}")
    return value


def _positive_number(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        value = math.nan
    if not (math.isfinite(value) and value > 0.0):
        raise argparse.ArgumentTypeError(f"must be a positive number, got {text!r}")
    return value


def _whole_number(minimum: int) -> Callable[[str], int]:
    def parse(text: str) -> int:
        try:
            value = int(text)
        except ValueError:
            value = minimum - 1
        if value < minimum:
            raise argparse.ArgumentTypeError(f"must be a whole number >= {minimum}, got {text!r}")
        return value

    return parse


def _add_planner_options(p: argparse.ArgumentParser) -> None:
    """The PlanOptions a user may set; unset ones keep the planner's defaults."""
    g = p.add_argument_group("planner options (default: the planner's PlanOptions)")
    g.add_argument(
        "--max-step",
        type=_positive_number,
        metavar="RAD",
        help="the most a joint may move between two rows (rad or m; default 0.1)",
    )
    g.add_argument(
        "--position-tolerance",
        type=_positive_number,
        metavar="M",
        help="a goal is reached within this position error (m; default 1e-4)",
    )
    g.add_argument(
        "--orientation-tolerance",
        type=_positive_number,
        metavar="RAD",
        help="and within this orientation error (rad; default 1e-3)",
    )
    g.add_argument(
        "--solver", metavar="NAME", help="the QP solver of qpsolvers (default daqp; e.g. osqp)"
    )
    g.add_argument(
        "--no-repair",
        dest="repair",
        action="store_const",
        const=False,
        default=None,
        help="qp stops where the limits block the screw instead of repairing the path",
    )
    g.add_argument(
        "--ik-samples",
        type=_whole_number(1),
        metavar="N",
        help="random starts of the goal IK the repairs use (default 12)",
    )
    g.add_argument(
        "--seed", type=_whole_number(0), metavar="N", help="seed of those starts (default 0)"
    )


def _bench_command(
    bench_sub: argparse._SubParsersAction,
    name: str,
    help: str,
    func: Callable[[argparse.Namespace], int],
    cases: tuple[int, str] | None = None,
) -> argparse.ArgumentParser:
    """A ``bench`` subcommand with ``--out``, ``--quick`` and, given ``cases``, ``--cases``."""
    p = bench_sub.add_parser(name, help=help)
    p.add_argument(
        "--out", default=OUT, help=f"output folder (default: {OUT}; the committed tables: results)"
    )
    if cases is not None:
        p.add_argument("--cases", type=_positive_int, default=cases[0], help=cases[1])
    p.add_argument("--quick", action="store_true", help="a few cases, for a smoke test")
    p.set_defaults(func=func)
    return p


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of ``sclerp-qp`` with all its subcommands."""
    parser = _Parser(
        prog="sclerp-qp",
        description="ScLERP path planning for robot arms, each step a QP with hard joint limits.",
    )
    parser.add_argument("--version", action="version", version=f"%(prog)s {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")

    door = sub.add_parser(
        "door",
        help="the seed paper's Baxter door task: approach, twist the knob, open",
        description="Plan the door task from q = 0 with pinv and/or qp; print a table and write "
        "DIR/<method>/<move>.csv (joint values in rad, then the end effector's x y z qw qx qy "
        "qz), the timed trajectory DIR/<method>/<move>_timed.csv (toppra, each move from rest to "
        "rest; t, then joint positions, <joint>_vel, <joint>_acc every --dt s), "
        "DIR/<method>/path.png, joints.png and joints_timed.png, DIR/comparison.png and "
        "DIR/summary.json. " + FOLDER_POLICY,
    )
    _add_output_options(door, f"{OUT}/door")
    _add_planner_options(door)
    door.add_argument(
        "--task",
        choices=("seed", "hinge"),
        default="seed",
        help="seed: the paper's poses exactly; hinge: the handle on the hinged leaf of "
        "scenes/baxter_door.xml, so the hand turns with the door (default: seed)",
    )
    door.add_argument(
        "--door-angle",
        type=float,
        metavar="DEG",
        help="how far the door opens, degrees (--task hinge only; default 22.5)",
    )
    door.set_defaults(func=_door)

    plan = sub.add_parser(
        "plan",
        help="plan a bundled arm or your own robot through one or more goal poses",
        description="Plan from --start through each --goal in turn (each move starts where the "
        "last ended). Same outputs as 'door', the moves named goal1, goal2, ...; the timed "
        "CSVs are parts of one trajectory through all goals (at rest between two only where the "
        "path turns back), their t continuing from move to move. " + FOLDER_POLICY,
    )
    plan.add_argument(
        "--robot",
        required=True,
        metavar="NAME|FILE",
        help="a bundled arm (baxter, panda, scara, ur5e), a screw description (.json; .toml "
        "on Python 3.11+) whose keys are the Robot.from_screws keywords (axes, points, home as a "
        "4x4 list, lower, upper; optional joint_types, names, velocity_limits), or a model file "
        "(.xml/.mjcf MJCF, .urdf; needs --ee)",
    )
    plan.add_argument("--ee", metavar="SITE", help="end-effector site (or body) of a model file")
    plan.add_argument(
        "--start",
        required=True,
        metavar="Q1,Q2,...",
        help="start joint values (rad or m); a first number may be negative",
    )
    plan.add_argument(
        "--goal",
        required=True,
        action="append",
        metavar="X,Y,Z,QW,QX,QY,QZ",
        help="a goal pose: position (m) and scalar-first unit quaternion; repeat for a sequence. "
        f"A quaternion of norm 1 within {QUATERNION_TOLERANCE:g} is normalised, any other is "
        "refused. A first number may be negative (--goal -0.1,... or --goal=-0.1,...)",
    )
    plan.add_argument(
        "--obstacle",
        action="append",
        metavar="KIND:NUMBERS",
        help="a static obstacle in the base frame (m): sphere:x,y,z,r, box:x,y,z,hx,hy,hz "
        "(half sizes) or capsule:x0,y0,z0,x1,y1,z1,r; repeat for several. The qp method keeps "
        "--clearance from each; every method's path is checked against them",
    )
    plan.add_argument(
        "--scene-obstacles",
        action="store_true",
        help="also avoid the static geoms of the model file (e.g. a door leaf, a table)",
    )
    plan.add_argument(
        "--clearance",
        type=_non_negative_number,
        default=0.01,
        metavar="M",
        help="clearance (m, >= 0, default 0.01)",
    )
    _add_output_options(plan, f"{OUT}/plan")
    _add_planner_options(plan)
    plan.set_defaults(func=_plan)

    bench = sub.add_parser("bench", help="run a benchmark and write its table to results/")
    bench_sub = bench.add_subparsers(dest="bench", metavar="WHAT", required=True)
    _bench_command(bench_sub, "screw", "ScLERP poses per second against mink", _bench_screw)
    b_plan = _bench_command(
        bench_sub, "plan", "pinv, qp and a stock mink loop on random cases", _bench_plan,
        cases=(100, "cases per arm and set"),
    )  # fmt: skip
    _add_batch_options(b_plan)
    _bench_command(
        bench_sub, "batch", "plans per second of plan_many on each backend with 1 and 2 workers",
        _bench_batch, cases=(96, "jobs per run (default: 96)"),
    )  # fmt: skip
    _bench_command(
        bench_sub, "step", "microseconds per row QP: mink's solve_ik, RowQP and the FK floor",
        _bench_step,
    )  # fmt: skip
    _bench_command(
        bench_sub, "reach", "goal IK on goals pressed against the joint limits: how many it misses",
        _bench_reach, cases=(250, "goals per arm"),
    )  # fmt: skip
    _bench_command(
        bench_sub, "bound",
        "SCARA global moves: the planner's deviation against a certified lower bound",
        _bench_bound, cases=(100, "SCARA global cases"),
    )  # fmt: skip
    _bench_command(
        bench_sub, "obstacles", "random local moves with a ball in the way: pinv, qp, qp avoiding",
        _bench_obstacles, cases=(40, "random cases per arm"),
    )  # fmt: skip
    _bench_command(
        bench_sub, "timing",
        "toppra trajectories: duration against the bang-bang bound, time to solve",
        _bench_timing, cases=(20, "random local moves per arm"),
    )  # fmt: skip
    scenes = sub.add_parser("scenes", help="regenerate the MJCF files in scenes/ from code")
    scenes.add_argument(
        "--check", action="store_true", help="only compare; exit 1 if a committed file differs"
    )
    scenes.set_defaults(func=_scenes)
    return parser


def _scenes(args: argparse.Namespace) -> int:
    from .scenes import main as scenes_main

    return scenes_main(["--check"] if args.check else [])


_NUMBER_LISTS = ("--start", "--goal")
"""Options whose value is a list of numbers that may begin with a minus sign."""


def _attach_negative_values(argv: Sequence[str]) -> list[str]:
    """``--start -0.1,0.2`` as ``--start=-0.1,0.2``: argparse takes a value that begins with
    ``-`` and is no plain number for an option and refuses it."""
    out: list[str] = []
    args = list(argv)
    i = 0
    while i < len(args):
        token = args[i]
        nxt = args[i + 1] if i + 1 < len(args) else ""
        if token in _NUMBER_LISTS and len(nxt) > 1 and nxt[0] == "-" and nxt[1] in "0123456789.":
            out.append(f"{token}={nxt}")
            i += 2
            continue
        out.append(token)
        i += 1
    return out


def _one_line(message: object) -> str:
    """A message on one line (MuJoCo's compile errors span several)."""
    return "; ".join(line.strip() for line in str(message).splitlines() if line.strip())


def main(argv: Sequence[str] | None = None) -> int:
    """Run ``sclerp-qp`` with ``argv`` (default: ``sys.argv[1:]``) and return the exit code."""
    parser = build_parser()
    args = parser.parse_args(_attach_negative_values(sys.argv[1:] if argv is None else argv))
    if getattr(args, "func", None) is None:
        parser.print_help()
        return 0
    try:
        return int(args.func(args))
    except SclerpQPError as exc:
        print(f"sclerp-qp: error: {_one_line(exc)}", file=sys.stderr)
        return 2
    except OSError as exc:
        where = f": {exc.filename}" if exc.filename else ""
        print(f"sclerp-qp: error: {_one_line(exc.strerror or exc)}{where}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("sclerp-qp: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
