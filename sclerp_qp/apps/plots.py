"""Matplotlib figures of planned paths: the end-effector path in 3D, the joints, pinv against qp.

The figures are built with the object-oriented API (:class:`matplotlib.figure.Figure`, no pyplot),
so they need no display and leave no global state behind. The arm's links are drawn as the chain
of joint anchors that MuJoCo computes (``data.xanchor``), from the first joint's parent body to the
end-effector site: the same picture as the seed paper's figures.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path

import mujoco
import numpy as np
from matplotlib.figure import Figure
from matplotlib.lines import Line2D
from numpy.typing import NDArray

from ..geometry.so3 import rotation_angle
from ..planning.result import PlanResult
from .atomic import atomic_path

MOVE_COLOURS = ("tab:blue", "tab:orange", "tab:green", "tab:purple", "tab:brown", "tab:olive")
METHOD_COLOURS = {"pinv": "tab:red", "qp": "tab:blue"}
TRIAD_LENGTH = 0.06
"""Length (m) of the goal frames' axes in :func:`path_figure`."""


def link_points(robot, q: NDArray) -> NDArray[np.float64]:
    """The arm's links at ``q`` as a polyline: (n + 2, 3) points in the world frame.

    The first point is the origin of the first joint's parent body, then each joint's anchor
    (``data.xanchor``), then the end-effector site. A fresh ``MjData`` is used, so the robot's own
    ``data`` is left untouched.

    Args:
        robot: A :class:`sclerp_qp.Robot`.
        q: (n,) joint values.
    """
    model = robot.model
    data = mujoco.MjData(model)
    data.qpos[np.asarray(robot.qpos_adr)] = q
    mujoco.mj_kinematics(model, data)
    joint_ids = [mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, n) for n in robot.names]
    base = data.xpos[model.body_parentid[model.jnt_bodyid[joint_ids[0]]]]
    return np.vstack([base, data.xanchor[joint_ids], data.site_xpos[_site_id(robot)]])


def _site_id(robot) -> int:
    site = robot.ee_site
    if isinstance(site, str):
        return mujoco.mj_name2id(robot.model, mujoco.mjtObj.mjOBJ_SITE, site)
    return int(site)


def path_figure(
    robot,
    plans: Sequence[PlanResult],
    moves: Sequence[str],
    title: str = "",
    obstacles: Sequence = (),
) -> Figure:
    """The end-effector path of a sequence of moves in 3D, with the arm at each move's ends.

    Each move's path has its own colour; the arm is drawn dashed at the move's first row and
    solid at its last; the goal's frame is drawn as x (red), y (green), z (blue) axes.

    Args:
        robot: The robot that was planned for.
        plans: One :class:`PlanResult` per move, in order.
        moves: The move names.
        title: The figure title.
        obstacles: :class:`~sclerp_qp.Sphere`, ``Box`` and ``Capsule`` primitives, drawn grey
            (names of scene geoms are skipped).
    """
    fig = Figure(figsize=(7.0, 6.5), layout="constrained")
    ax = fig.add_subplot(projection="3d", proj_type="ortho")
    points = []
    for i, (move, plan) in enumerate(zip(moves, plans, strict=True)):
        colour = MOVE_COLOURS[i % len(MOVE_COLOURS)]
        p = plan.poses[:, :3, 3]
        ax.plot(*p.T, color=colour, lw=2.0, label=f"{move} ({plan.status})")
        for row, style in ((0, "--"), (-1, "-")):
            chain = link_points(robot, plan.q[row])
            ax.plot(*chain.T, style, color=colour, lw=1.2, alpha=0.8, marker="o", ms=3)
            points.append(chain)
        goal = plan.T_goal
        for axis, c in zip(range(3), ("r", "g", "b"), strict=True):
            tip = goal[:3, 3] + TRIAD_LENGTH * goal[:3, axis]
            ax.plot(*np.vstack([goal[:3, 3], tip]).T, color=c, lw=1.5)
        ax.scatter(*goal[:3, 3], color=colour, marker="*", s=80)
        points.append(p)
    for obstacle in obstacles:
        if not isinstance(obstacle, str):
            points.append(draw_obstacle(ax, obstacle))
    _equal_axes(ax, np.vstack(points))
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.set_zlabel("z (m)")
    handles, _ = ax.get_legend_handles_labels()
    handles += [
        Line2D([], [], color="0.35", ls="--", marker="o", ms=3, lw=1.2, label="arm, move start"),
        Line2D([], [], color="0.35", ls="-", marker="o", ms=3, lw=1.2, label="arm, move end"),
        Line2D(
            [],
            [],
            color="0.35",
            ls="",
            marker="*",
            ms=9,
            label="goal, its x y z axes red green blue",
        ),
    ]
    ax.legend(handles=handles, loc="upper left", fontsize="small")
    ax.set_title(title or "end-effector path")
    return fig


OBSTACLE_COLOUR = "0.45"


def _ball(ax, centre: NDArray, radius: float) -> NDArray[np.float64]:
    u, v = np.meshgrid(np.linspace(0, 2 * np.pi, 24), np.linspace(0, np.pi, 12))
    x = centre[0] + radius * np.cos(u) * np.sin(v)
    y = centre[1] + radius * np.sin(u) * np.sin(v)
    z = centre[2] + radius * np.cos(v)
    ax.plot_surface(x, y, z, color=OBSTACLE_COLOUR, alpha=0.35, linewidth=0)
    return np.array([centre - radius, centre + radius])


def draw_obstacle(ax, obstacle) -> NDArray[np.float64]:
    """Draw a Sphere, Box or Capsule on the 3D axes ``ax``; return points bounding it."""
    from ..robot.obstacles import Box, Capsule, Sphere

    if isinstance(obstacle, Sphere):
        return _ball(ax, np.array(obstacle.center), obstacle.radius)
    if isinstance(obstacle, Capsule):
        p0, p1, r = np.array(obstacle.p0), np.array(obstacle.p1), obstacle.radius
        ends = np.vstack([_ball(ax, p0, r), _ball(ax, p1, r)])
        axis = (p1 - p0) / np.linalg.norm(p1 - p0)
        side = np.cross(axis, [1.0, 0.0, 0.0] if abs(axis[0]) < 0.9 else [0.0, 1.0, 0.0])
        side /= np.linalg.norm(side)
        for angle in np.linspace(0.0, 2 * np.pi, 8, endpoint=False):
            offset = r * (np.cos(angle) * side + np.sin(angle) * np.cross(axis, side))
            ax.plot(*np.vstack([p0 + offset, p1 + offset]).T, color=OBSTACLE_COLOUR, lw=1.0)
        return ends
    if isinstance(obstacle, Box):
        signs = np.array([[x, y, z] for x in (-1, 1) for y in (-1, 1) for z in (-1, 1)])
        corners = (
            np.array(obstacle.center)
            + (signs * np.array(obstacle.half_sizes)) @ np.asarray(obstacle.R).T
        )
        for i in range(8):
            for j in range(i + 1, 8):
                if np.count_nonzero(signs[i] != signs[j]) == 1:
                    ax.plot(*corners[[i, j]].T, color=OBSTACLE_COLOUR, lw=1.2)
        return corners
    raise TypeError(f"not an obstacle primitive: {obstacle!r}")


def _equal_axes(ax, points: NDArray) -> None:
    lo, hi = points.min(axis=0), points.max(axis=0)
    centre, half = (lo + hi) / 2.0, max(float((hi - lo).max()) / 2.0, 0.05) * 1.05
    ax.set_xlim(centre[0] - half, centre[0] + half)
    ax.set_ylim(centre[1] - half, centre[1] + half)
    ax.set_zlim(centre[2] - half, centre[2] + half)
    ax.set_box_aspect((1.0, 1.0, 1.0))


def _stack(plans: Sequence[PlanResult]) -> tuple[NDArray, list[int]]:
    """All rows of a sequence, and the index at which each move starts."""
    starts = list(np.cumsum([0] + [p.rows for p in plans[:-1]]))
    return np.vstack([p.q for p in plans]), [int(s) for s in starts]


def _units(robot) -> list[str]:
    ids = [mujoco.mj_name2id(robot.model, mujoco.mjtObj.mjOBJ_JOINT, n) for n in robot.names]
    slide = mujoco.mjtJoint.mjJNT_SLIDE
    return ["m" if robot.model.jnt_type[j] == slide else "rad" for j in ids]


def joints_figure(
    robot, plans: Sequence[PlanResult], moves: Sequence[str], title: str = ""
) -> Figure:
    """Each joint against step, its limits shaded, the rows outside the limits marked.

    The region outside each joint's limits is shaded red and every row that enters it is marked
    with a red cross; dotted vertical lines separate the moves.

    Args:
        robot: The robot that was planned for.
        plans: One :class:`PlanResult` per move, in order.
        moves: The move names.
        title: The figure title.
    """
    q, starts = _stack(plans)
    n = q.shape[1]
    ncols = 1 if n <= 3 else 2
    nrows = -(-n // ncols)
    fig = Figure(figsize=(5.0 * ncols, 1.9 * nrows + 0.6), layout="constrained")
    axes = fig.subplots(nrows, ncols, sharex=True, squeeze=False).ravel()
    steps = np.arange(len(q))
    lower, upper = np.asarray(robot.lower), np.asarray(robot.upper)
    for j, (ax, unit) in enumerate(zip(axes, _units(robot), strict=False)):
        lo, hi = lower[j], upper[j]
        span = max(hi - lo, 1e-6)
        y_min = min(lo, q[:, j].min()) - 0.08 * span
        y_max = max(hi, q[:, j].max()) + 0.08 * span
        ax.axhspan(y_min, lo, color="tab:red", alpha=0.15, lw=0)
        ax.axhspan(hi, y_max, color="tab:red", alpha=0.15, lw=0)
        ax.axhline(lo, color="tab:red", lw=0.8, ls="--")
        ax.axhline(hi, color="tab:red", lw=0.8, ls="--")
        ax.plot(steps, q[:, j], color="k", lw=1.2)
        outside = (q[:, j] < lo) | (q[:, j] > hi)
        if outside.any():
            ax.plot(steps[outside], q[outside, j], "x", color="tab:red", ms=4, label="outside")
            ax.legend(loc="best", fontsize="x-small")
        for s in starts[1:]:
            ax.axvline(s, color="0.5", lw=0.8, ls=":")
        ax.set_ylim(y_min, y_max)
        ax.set_ylabel(f"{robot.names[j]} ({unit})")
    for ax in axes[n:]:
        ax.set_visible(False)
    for ax in axes[max(n - ncols, 0) : n]:
        ax.set_xlabel("step")
        ax.xaxis.set_tick_params(labelbottom=True)
    for s, move in zip(starts, moves, strict=True):
        axes[0].annotate(
            move, (s, 1.0), xycoords=("data", "axes fraction"), fontsize="small", va="bottom"
        )
    fig.suptitle(title or "joint values; limits dashed, outside shaded, violations marked x")
    return fig


TIMED_PLOT_STEP = 0.002
"""Sampling step (s) of the curves in :func:`timed_figure`."""

ACCELERATION_COLOUR = "#9fb6d3"
"""The fill of the acceleration panels of :func:`timed_figure`."""


def timed_figure(robot, timed: Sequence, moves: Sequence[str], title: str = "") -> Figure:
    """Each joint's position, velocity and acceleration against time, outside the limits shaded.

    One row per joint, three columns (q, q̇, q̈; the acceleration drawn as an area about zero,
    ticked at its limits);
    the shaded bands lie beyond the joint limits, ``±velocity_limits`` and
    ``±acceleration_limits`` of the trajectory. Dotted vertical lines separate the moves, which
    follow each other in time.

    Args:
        robot: The robot.
        timed: One :class:`~sclerp_qp.apps.output.TimedMove` per move, in order.
        moves: The move names.
        title: The figure title.
    """
    from .timed import timeline

    t, q, qd, qdd, _, starts = timeline(timed, TIMED_PLOT_STEP)
    traj = timed[0].trajectory
    n = q.shape[1]
    fig = Figure(figsize=(12.0, 1.6 * n + 0.9), layout="constrained")
    axes = fig.subplots(n, 3, sharex=True, squeeze=False)
    units = _units(robot)
    limits = (
        (np.asarray(robot.lower), np.asarray(robot.upper)),
        (-traj.velocity_limits, traj.velocity_limits),
        (-traj.acceleration_limits, traj.acceleration_limits),
    )
    for j in range(n):
        for col, (values, (lo, hi), kind) in enumerate(
            zip((q, qd, qdd), limits, ("", "/s", "/s²"), strict=True)
        ):
            ax = axes[j, col]
            span = max(hi[j] - lo[j], 1e-6)
            y_min = min(lo[j], values[:, j].min()) - 0.08 * span
            y_max = max(hi[j], values[:, j].max()) + 0.08 * span
            ax.axhspan(y_min, lo[j], color="tab:red", alpha=0.15, lw=0)
            ax.axhspan(hi[j], y_max, color="tab:red", alpha=0.15, lw=0)
            if col < 2:
                ax.plot(t, values[:, j], color="k", lw=1.0)
            else:  # piecewise, with a jump at every gridpoint: an area reads calmer than a line
                ax.fill_between(t, 0.0, values[:, j], color=ACCELERATION_COLOUR, lw=0)
                ax.axhline(0.0, color="0.3", lw=0.5)
                ax.set_yticks([lo[j], 0.0, hi[j]], [f"{lo[j]:.3g}", "0", f"{hi[j]:.3g}"])
            for s in starts[1:]:
                ax.axvline(s, color="0.5", lw=0.8, ls=":")
            ax.set_ylim(y_min, y_max)
            ax.set_ylabel(f"{robot.names[j]} ({units[j]}{kind})", fontsize="small")
    for col, label in enumerate(("position", "velocity", "acceleration")):
        axes[0, col].set_title(label, fontsize="medium", pad=14)
        axes[-1, col].set_xlabel("t (s)")
    for s, move in zip(starts, moves, strict=True):
        axes[0, 0].annotate(
            move, (s, 1.0), xycoords=("data", "axes fraction"), fontsize="small", va="bottom"
        )
    fig.suptitle(title or "timed joints; outside the limits shaded")
    return fig


def comparison_figure(
    robot, results: Mapping[str, Sequence[PlanResult]], moves: Sequence[str], title: str = ""
) -> Figure:
    """Methods side by side: their end-effector paths, limit excursions and distance to the goal.

    The first method's path is drawn wide and pale under the others, so it stays visible where
    they coincide. The middle panel names, per method, the joint that leaves its limits farthest
    (and where); in both step panels each method's move boundaries are dotted in its colour and
    labelled with the move that starts there.

    Args:
        robot: The robot that was planned for.
        results: For each method (``"pinv"``, ``"qp"``), one :class:`PlanResult` per move.
        moves: The move names.
        title: The figure title.
    """
    fig = Figure(figsize=(15.0, 4.8), layout="constrained")
    ax3 = fig.add_subplot(1, 3, 1, projection="3d", proj_type="ortho")
    ax_lim = fig.add_subplot(1, 3, 2)
    ax_goal = fig.add_subplot(1, 3, 3)
    lower, upper = np.asarray(robot.lower), np.asarray(robot.upper)
    points = []
    for k, (method, plans) in enumerate(results.items()):
        colour = METHOD_COLOURS.get(method, MOVE_COLOURS[k % len(MOVE_COLOURS)])
        p = np.vstack([plan.poses[:, :3, 3] for plan in plans])
        under = k == 0 and len(results) > 1
        ax3.plot(
            *p.T, color=colour, lw=5.0 if under else 1.8, alpha=0.45 if under else 1.0, label=method
        )
        points.append(p)
        q, starts = _stack(plans)
        outside = np.maximum(np.maximum(lower - q, q - upper), 0.0)
        excursion = outside.max(axis=1)
        ax_lim.plot(excursion, color=colour, lw=1.4, label=_worst_joint(robot, method, q, outside))
        if excursion.max() > 0.0:
            row = int(np.argmax(excursion))
            j = int(np.argmax(outside[row]))
            limit = lower[j] if q[row, j] < lower[j] else upper[j]
            ax_lim.annotate(
                f"{robot.names[j]} = {q[row, j]:.2f} (limit {limit:.2f})",
                (row, excursion[row]),
                xytext=(0, -12),
                textcoords="offset points",
                ha="right" if row > len(q) / 2 else "left",
                fontsize="small",
                color=colour,
            )
        distance = np.concatenate([_distance_to_goal(pl) for pl in plans])
        ax_goal.semilogy(np.maximum(distance[:, 0], 1e-7), color=colour, lw=1.4, label=method)
        ax_goal.semilogy(np.maximum(distance[:, 1], 1e-7), color=colour, lw=1.0, ls="--")
        for ax in (ax_lim, ax_goal):
            _move_boundaries(ax, starts, moves, colour, k)
    for plans in list(results.values())[:1]:
        for plan in plans:
            ax3.scatter(*plan.T_goal[:3, 3], color="k", marker="*", s=60)
            points.append(plan.T_goal[None, :3, 3])
    _equal_axes(ax3, np.vstack(points))
    ax3.set_xlabel("x (m)")
    ax3.set_ylabel("y (m)")
    ax3.set_zlabel("z (m)")
    ax3.set_title("end-effector paths (goals *)")
    ax3.legend(fontsize="small")
    ax_lim.set_xlabel("step")
    ax_lim.set_ylabel("largest excursion outside the limits (rad)")
    ax_lim.set_title("joint limits", pad=8 + 9 * len(results))
    ax_lim.legend(fontsize="small", loc="center right")
    ax_goal.set_xlabel("step")
    ax_goal.set_ylabel("to the move's goal: position (m), rotation (rad) dashed")
    ax_goal.set_title("progress to each move's goal", pad=8 + 9 * len(results))
    ax_goal.legend(fontsize="small", loc="lower left")
    if title:
        fig.suptitle(title)
    return fig


def _worst_joint(robot, method: str, q: NDArray, outside: NDArray) -> str:
    """A legend entry: the method and the joint that leaves its limits farthest, if any."""
    if not outside.any():
        return f"{method}: every joint inside its limits"
    j = int(np.argmax(outside.max(axis=0)))
    first = int(np.flatnonzero(outside[:, j] > 0.0)[0])
    return f"{method}: {robot.names[j]} outside from step {first}"


def _move_boundaries(ax, starts: Sequence[int], moves: Sequence[str], colour: str, k: int) -> None:
    """Dotted lines where each move after the first starts, and every move's name at its start
    (above the panel; the k-th method's names one line higher)."""
    for s in starts[1:]:
        ax.axvline(s, color=colour, lw=0.8, ls=":", alpha=0.8)
    for s, move in zip(starts, moves, strict=True):
        ax.annotate(
            move,
            (s, 1.0),
            xycoords=("data", "axes fraction"),
            xytext=(1, 1 + 9 * k),
            textcoords="offset points",
            fontsize="x-small",
            color=colour,
            va="bottom",
        )


def _distance_to_goal(plan: PlanResult) -> NDArray[np.float64]:
    """(N, 2): each row's distance (m) and rotation angle (rad) from the goal pose."""
    T_goal = plan.T_goal
    position = np.linalg.norm(plan.poses[:, :3, 3] - T_goal[:3, 3], axis=1)
    R_err = np.einsum("nji,jk->nik", plan.poses[:, :3, :3], T_goal[:3, :3])
    return np.column_stack([position, rotation_angle(R_err)])


def save(fig: Figure, path: str | Path, dpi: int = 110) -> Path:
    """Save ``fig`` as ``path`` (format from the suffix), creating the folder if needed."""
    path = Path(path)
    with atomic_path(path) as temp:
        fig.savefig(temp, dpi=dpi, format=path.suffix[1:] or None)
    return path
