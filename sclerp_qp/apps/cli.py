"""The ``sclerp-qp`` command.

Every subcommand turns the package's input errors into one line on stderr and exit code 2; a run
whose ``qp`` moves (or the moves of the one method asked for) did not all succeed exits with 1,
naming them on stderr. Slow steps report their progress on stderr (a tqdm bar on a terminal),
results go to stdout.
"""

from __future__ import annotations

import argparse
import dataclasses
import importlib
import math
import sys
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from ..errors import InvalidInputError, SclerpQPError
from ..robot.files import MODEL_FILES, load_robot
from .arguments import (
    attach_negative_values,
    checked_margin,
    methods,
    parse_goal,
    parse_obstacle,
    parse_start,
    planner_options,
    timing_options,
)
from .parser import build_parser
from .stage import stage

__all__ = ["main"]


def _note(message: str) -> None:
    print(f"sclerp-qp: {message}", file=sys.stderr)


# --- subcommands -------------------------------------------------------------------------------


def _door(args: argparse.Namespace) -> int:
    from .door import SEED_DOOR_ANGLE, hinge_task, run_door, seed_task
    from .door_scene import default_scene, door_qpos

    if args.door_angle is not None and args.task != "hinge":
        raise InvalidInputError("--door-angle applies to --task hinge (the seed's angle is fixed)")
    if args.task == "hinge":
        angle = SEED_DOOR_ANGLE if args.door_angle is None else math.radians(args.door_angle)
        task = hinge_task(angle)
    else:
        task = seed_task()
    options = planner_options(args)
    report = run_door(
        args.out,
        methods(args.method),
        task,
        render=args.render,
        force=args.force,
        progress=lambda message: stage(message, bar=message.startswith("planning")),
        **timing_options(args),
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
    from .folder import prepare_out_dir
    from .pipeline import TimingOptions, describe_goals, plan_methods, write_outputs

    timing = TimingOptions(**timing_options(args), through=True)
    planner = planner_options(args)
    if Path(args.robot).suffix.lower() in MODEL_FILES and not args.ee:
        raise InvalidInputError(f"--ee SITE is required with the model file {args.robot!r}")
    robot = load_robot(args.robot, args.ee)
    q_start = parse_start(args.start, robot.n)
    goals = [parse_goal(g, i) for i, g in enumerate(args.goal, start=1)]
    obstacles = [parse_obstacle(o, i) for i, o in enumerate(args.obstacle or [], start=1)]
    if args.scene_obstacles:
        obstacles.append("scene")
    options = {"obstacles": tuple(obstacles), "clearance": args.clearance} if obstacles else {}
    if obstacles and args.safety_margin is not None:
        options["safety_margin"] = checked_margin(args.safety_margin)
    options.update(planner)
    moves = tuple(f"goal{i}" for i in range(1, len(goals) + 1))
    out = prepare_out_dir(args.out, args.force)
    results = plan_methods(
        robot,
        q_start,
        goals,
        methods(args.method),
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
    _show(written, robot, args.view)
    return _exit_status(results, moves)


def _path(args: argparse.Namespace) -> int:
    from ..planning.cartesian.planner import plan_path
    from .folder import prepare_out_dir
    from .path_outputs import MOVE, as_move, waypoint_summary
    from .pipeline import TimingOptions, describe_goals, write_outputs
    from .pose_file import read_poses

    timing = TimingOptions(**timing_options(args))
    planner = planner_options(args)
    planner.pop("repair", None)  # plan_path has no screw to repair
    if Path(args.robot).suffix.lower() in MODEL_FILES and not args.ee:
        raise InvalidInputError(f"--ee SITE is required with the model file {args.robot!r}")
    robot = load_robot(args.robot, args.ee)
    q_start = None if args.start is None else parse_start(args.start, robot.n)
    poses = read_poses(args.poses)
    obstacles = [parse_obstacle(o, i) for i, o in enumerate(args.obstacle or [], start=1)]
    if args.scene_obstacles:
        obstacles.append("scene")
    out = prepare_out_dir(args.out, args.force)
    with stage(f"planning a path of {len(poses)} waypoints"):
        result = plan_path(
            robot,
            poses,
            q_start,
            obstacles=tuple(obstacles),
            clearance=args.clearance,
            max_waypoint_step=args.max_waypoint_step,
            **planner,
        )
    render = None
    if args.render:
        render = _plan_render(robot, result.q[0], [poses[-1]], obstacles, (MOVE,))
    written = write_outputs(
        out,
        robot,
        (MOVE,),
        {"qp": (as_move(result),)},
        timing,
        title=Path(args.robot).stem,
        obstacles=obstacles,
        stage=stage,
        render=render,
        summary={
            "robot": args.robot,
            "joints": list(robot.names),
            "q_start": None if q_start is None else q_start.tolist(),
            "poses": str(args.poses),
            "goals": describe_goals((MOVE,), [poses[-1]], 12),
            "obstacles": [_describe_obstacle(o) for o in obstacles],
            "clearance": args.clearance if obstacles else None,
            "waypoints": waypoint_summary(result),
        },
    )
    _show(written, robot, args.view)
    if not result.success:
        _note(f"qp/{MOVE} failed ({result.status}): {result.message}")
        return 1
    return 0


def _plan_render(robot, q_start, goals, obstacles, moves):
    """The renders of ``plan``: key frames and a GIF per method in the robot's own model."""
    from .pipeline import RenderStep
    from .plots import link_points
    from .render import GIF_FRAME_SECONDS, Camera, render_motion, robot_qpos, scene_model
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
                robot_qpos(robot, [q]),
                [0, *ends],
                ["start", *moves],
                out / method,
                camera,
                frame_seconds=GIF_FRAME_SECONDS,
                stills=robot_qpos(robot, plans)[rows],
            )
        return files

    return RenderStep("rendering", draw)


def _show(written, robot, view: bool) -> None:
    """Print what a run wrote (the table, notes, the folder) and, with ``view``, play the first
    method's timed motion in MuJoCo's viewer."""
    from .output import format_table

    print(format_table(written.summaries))
    _timing_notes(written.summaries)
    if written.render_note:
        _note(written.render_note)
    print(f"wrote {len(written.files)} files to {written.out_dir}")
    if view:
        from .render import GIF_FRAME_SECONDS, RenderUnavailable, robot_qpos
        from .render import view as play
        from .timed import timeline

        try:
            t, q, *_ = timeline(next(iter(written.timed.values())), GIF_FRAME_SECONDS)
            play(robot.model, robot_qpos(robot, [q]), seconds=float(t[-1]))
        except RenderUnavailable as exc:
            _note(f"--view: {exc}")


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


def _timing_notes(summaries) -> None:
    for s in summaries:
        if s.timing_warning:
            _note(f"timed {s.method}/{s.move}: {s.timing_warning}")


def _bench(args: argparse.Namespace) -> int:
    """``sclerp-qp bench NAME``: ``sclerp_qp.apps.bench.NAME.run`` with the options given."""
    options = {"out_dir": args.out, "quick": args.quick}
    if hasattr(args, "cases"):
        options["cases"] = args.cases
    if args.bench == "plan":
        backend = args.backend or ("serial" if args.workers == 1 else "process")
        options.update(workers=args.workers, backend=backend, address=args.address)
    importlib.import_module(f"{__package__}.bench.{args.bench}").run(**options)
    return 0


def _scenes(args: argparse.Namespace) -> int:
    from .scenes import main as scenes_main

    return scenes_main(["--check"] if args.check else [])


def _one_line(message: object) -> str:
    """A message on one line (MuJoCo's compile errors span several)."""
    return "; ".join(line.strip() for line in str(message).splitlines() if line.strip())


COMMANDS = {"door": _door, "plan": _plan, "path": _path, "bench": _bench, "scenes": _scenes}
"""The function that runs each subcommand of :func:`~sclerp_qp.apps.parser.build_parser`."""


def main(argv: Sequence[str] | None = None) -> int:
    """Run ``sclerp-qp`` with ``argv`` (default: ``sys.argv[1:]``) and return the exit code."""
    parser = build_parser()
    args = parser.parse_args(attach_negative_values(sys.argv[1:] if argv is None else argv))
    if args.command is None:
        parser.print_help()
        return 0
    try:
        return int(COMMANDS[args.command](args))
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
