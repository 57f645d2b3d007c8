"""The argument parser of ``sclerp-qp``: its subcommands, their options and their help."""

from __future__ import annotations

import argparse
from typing import NoReturn

from .. import __version__
from .arguments import (
    deviation_bound,
    non_negative_number,
    positive_int,
    positive_number,
    whole_number,
)
from .pose_file import QUATERNION_TOLERANCE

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


def _add_output_options(p: argparse.ArgumentParser, default: str, methods: bool = True) -> None:
    p.add_argument(
        "--out", default=default, metavar="DIR", help=f"output folder (default: {default})"
    )
    if methods:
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
        "(s, default 0.01, at least 1e-4)",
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


def _add_batch_options(p: argparse.ArgumentParser) -> None:
    p.add_argument(
        "--workers",
        type=positive_int,
        default=1,
        metavar="N",
        help="cases planned at once (default: 1, in this process)",
    )
    p.add_argument(
        "--backend",
        choices=("process", "ray"),
        help="where the workers run: a local process pool (loky), or Ray (the extra "
        "sclerp_qp[ray]; a local Ray unless --address joins a cluster); default: process when "
        "--workers > 1",
    )
    p.add_argument(
        "--address", metavar="ADDR", help="the Ray cluster to join, e.g. auto (--backend ray)"
    )


def _add_planner_options(p: argparse.ArgumentParser) -> None:
    """The PlanOptions a user may set; unset ones keep the planner's defaults."""
    g = p.add_argument_group("planner options (default: the planner's PlanOptions)")
    g.add_argument(
        "--max-step",
        type=positive_number,
        metavar="RAD",
        help="the most a joint may move between two rows (rad or m; default 0.1)",
    )
    g.add_argument(
        "--position-tolerance",
        type=positive_number,
        metavar="M",
        help="a goal is reached within this position error (m; default 1e-4)",
    )
    g.add_argument(
        "--orientation-tolerance",
        type=positive_number,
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
        type=whole_number(0),
        metavar="N",
        help="random starts of the goal IK the repairs use (default 12, at most 1000)",
    )
    g.add_argument(
        "--seed", type=whole_number(0), metavar="N", help="seed of those starts (default 0)"
    )
    g.add_argument(
        "--max-deviation",
        type=deviation_bound,
        metavar="M,RAD",
        help="the most any row may leave the screw (m, rad); a repair beyond it ends with status "
        "deviation_exceeded (default: no bound)",
    )


BENCHES: dict[str, tuple[str, tuple[int, str] | None]] = {
    "screw": ("ScLERP poses per second against mink", None),
    "plan": ("pinv, qp and a stock mink loop on random cases", (100, "cases per arm and set")),
    "batch": (
        "plans per second of plan_many on each backend with 1 and 2 workers",
        (96, "jobs per run (default: 96)"),
    ),
    "step": ("microseconds per row QP: mink's solve_ik, RowQP and the FK floor", None),
    "reach": (
        "goal IK on goals pressed against the joint limits: how many it misses",
        (250, "goals per arm"),
    ),
    "bound": (
        "SCARA global moves: the planner's deviation against a certified lower bound",
        (100, "SCARA global cases"),
    ),
    "obstacles": (
        "random local moves with a ball in the way: pinv, qp, qp avoiding",
        (40, "random cases per arm"),
    ),
    "timing": (
        "toppra trajectories: duration against the bang-bang bound, time to solve",
        (20, "random local moves per arm"),
    ),
    "cartesian": (
        "whole Cartesian paths (TORM, own shapes): plan_path against a stock mink loop",
        (3, "placements per shape and arm"),
    ),
}
"""Each ``bench`` subcommand: its help and, where it draws cases, their default number and help.
``sclerp-qp bench NAME`` runs ``sclerp_qp.apps.bench.NAME.run``."""


def _add_bench(bench_sub: argparse._SubParsersAction, name: str) -> argparse.ArgumentParser:
    """A ``bench`` subcommand with ``--out``, ``--quick`` and, where it draws cases, ``--cases``."""
    help, cases = BENCHES[name]
    p = bench_sub.add_parser(name, help=help)
    p.add_argument(
        "--out", default=OUT, help=f"output folder (default: {OUT}; the committed tables: results)"
    )
    if cases is not None:
        p.add_argument("--cases", type=positive_int, default=cases[0], help=cases[1])
    p.add_argument("--quick", action="store_true", help="a few cases, for a smoke test")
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
        type=non_negative_number,
        default=0.01,
        metavar="M",
        help="clearance (m, >= 0, default 0.01)",
    )
    plan.add_argument(
        "--safety-margin",
        type=non_negative_number,
        default=None,
        metavar="M",
        help="distance the qp rows keep beyond the clearance for their linearisation "
        "(m, 0 to 0.05, default 0.002)",
    )
    _add_output_options(plan, f"{OUT}/plan")
    _add_planner_options(plan)

    path = sub.add_parser(
        "path",
        help="plan one path through every waypoint of a Cartesian path (plan_path)",
        description="Plan one joint path through the waypoints of --poses (a CSV of "
        "x,y,z,qw,qx,qy,qz rows, metres and a scalar-first unit quaternion; an optional header "
        "line and an optional index column first), over the arm's IK branches, every waypoint "
        "within the tolerances and no joint changing more than --max-waypoint-step between two "
        "waypoints. Same outputs as 'plan', the move named path; summary.json adds each "
        "waypoint's row and errors under 'waypoints'. " + FOLDER_POLICY,
    )
    path.add_argument(
        "--robot",
        required=True,
        metavar="NAME|FILE",
        help="as for 'plan': a bundled arm, a screw description or a model file (needs --ee)",
    )
    path.add_argument("--ee", metavar="SITE", help="end-effector site (or body) of a model file")
    path.add_argument("--poses", required=True, metavar="FILE.csv", help="the waypoints")
    path.add_argument(
        "--start",
        metavar="Q1,Q2,...",
        help="start joint values (rad or m): the path starts with a screw move from there to "
        "the first waypoint; default: the planner chooses the first waypoint's configuration",
    )
    path.add_argument(
        "--obstacle",
        action="append",
        metavar="KIND:NUMBERS",
        help="a static obstacle, as for 'plan'; repeat for several",
    )
    path.add_argument(
        "--scene-obstacles", action="store_true", help="also avoid the model file's static geoms"
    )
    path.add_argument(
        "--clearance",
        type=non_negative_number,
        default=0.01,
        metavar="M",
        help="clearance (m, >= 0, default 0.01)",
    )
    path.add_argument(
        "--max-waypoint-step",
        type=positive_number,
        metavar="RAD",
        help="the largest change of a revolute joint between consecutive waypoints (rad; "
        "default 7 degrees, CppFlow's mjac; prismatic joints 2 cm)",
    )
    _add_output_options(path, f"{OUT}/path", methods=False)
    _add_planner_options(path)

    bench = sub.add_parser("bench", help="run a benchmark and write its table to DIR")
    bench_sub = bench.add_subparsers(dest="bench", metavar="WHAT", required=True)
    for name in BENCHES:
        p = _add_bench(bench_sub, name)
        if name == "plan":
            _add_batch_options(p)
    scenes = sub.add_parser("scenes", help="regenerate the MJCF files in scenes/ from code")
    scenes.add_argument(
        "--check", action="store_true", help="only compare; exit 1 if a committed file differs"
    )
    return parser
