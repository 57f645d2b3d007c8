"""Move Baxter's hand along a screw while its forearm keeps 1 cm clear of a ball.

``scenes/baxter_obstacle.xml`` puts a 16 cm ball where the forearm passes on the unobstructed
path. Planned without the ball, ``pinv`` and ``qp`` sweep through it; with
``obstacles=("ball",)`` the ``qp`` method swings the elbow down and aside, and the hand stays on
the screw.

Run ``python examples/obstacle_avoidance.py [OUT]``; writes ``paths.png`` (each arm at its row
closest to the ball, and the ball) and ``clearance.png`` (the robot-ball distance per row) into
``out/examples/obstacle_avoidance/`` (or OUT; ``results/obstacles`` holds the committed ones).
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
from matplotlib.figure import Figure

import sclerp_qp
from sclerp_qp.apps.obstacle_scene import obstacle_task, scene_file
from sclerp_qp.apps.plots import link_points, save
from sclerp_qp.ik.collision import ObstacleAvoidance
from sclerp_qp.robot.obstacles import Sphere

CLEARANCE = 0.01
COLOURS = {"pinv, no ball": "tab:red", "qp, no ball": "tab:orange", "qp, avoiding": "tab:blue"}


def draw_sphere(ax, ball: Sphere, colour: str = "tab:cyan") -> None:
    """A wireframe ball on a 3D axes."""
    u, v = np.meshgrid(np.linspace(0, 2 * np.pi, 24), np.linspace(0, np.pi, 12))
    x = ball.center[0] + ball.radius * np.cos(u) * np.sin(v)
    y = ball.center[1] + ball.radius * np.sin(u) * np.sin(v)
    z = ball.center[2] + ball.radius * np.cos(v)
    ax.plot_wireframe(x, y, z, color=colour, lw=0.5, alpha=0.6)


def main(out_dir: str = "out/examples/obstacle_avoidance") -> dict:
    arm = sclerp_qp.Robot.from_mjcf(scene_file(), "ee")  # Baxter and the geom "ball"
    task = obstacle_task(arm)
    plans = {
        "pinv, no ball": sclerp_qp.plan(arm, task.q_start, task.T_goal, "pinv"),
        "qp, no ball": sclerp_qp.plan(arm, task.q_start, task.T_goal, "qp"),
        "qp, avoiding": sclerp_qp.plan(
            arm, task.q_start, task.T_goal, "qp", obstacles=("ball",), clearance=CLEARANCE
        ),
    }
    judge = ObstacleAvoidance(arm, ["ball"], CLEARANCE)  # mj_geomDistance on every row
    clearance = {name: judge.path_clearance(p.q) for name, p in plans.items()}
    for name, p in plans.items():
        c = clearance[name].minimum
        print(
            f"{name:<14} {p.status!s:<8} {p.rows:>4} rows, closest {1e3 * c.distance:7.1f} mm "
            f"({c.robot_geom} to {c.obstacle}), deviation {1e3 * p.max_deviation_position:.3f} mm"
        )

    fig = Figure(figsize=(7.0, 6.5), layout="constrained")
    ax = fig.add_subplot(projection="3d")
    draw_sphere(ax, task.obstacle)
    for name, p in plans.items():
        ax.plot(*p.poses[:, :3, 3].T, color=COLOURS[name], lw=2.0, label=f"{name} ({p.status})")
        worst = clearance[name].worst_row
        ax.plot(*link_points(arm, p.q[worst]).T, "-o", color=COLOURS[name], lw=1.2, ms=3)
    ax.plot(*link_points(arm, task.q_start).T, "--", color="0.4", lw=1.0, label="start")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.set_zlabel("z (m)")
    points = np.vstack(
        [p.poses[:, :3, 3] for p in plans.values()] + [link_points(arm, task.q_start)]
    )
    centre, half = (points.min(0) + points.max(0)) / 2.0, np.ptp(points, axis=0).max() / 2.0
    ax.set(xlim=centre[0] + [-half, half], ylim=centre[1] + [-half, half])
    ax.set_zlim(centre[2] - half, centre[2] + half)
    ax.set_box_aspect((1.0, 1.0, 1.0))  # equal scales: the ball is round
    ax.legend(loc="upper left", fontsize="small")
    ax.set_title("hand paths; each arm drawn at its row closest to the ball")

    fig2 = Figure(figsize=(7.0, 3.8), layout="constrained")
    ax2 = fig2.add_subplot()
    for name, p in plans.items():
        tau = np.linspace(0.0, 1.0, p.rows)
        ax2.plot(tau, 1e3 * clearance[name].per_row, color=COLOURS[name], label=name)
    ax2.axhline(1e3 * CLEARANCE, color="k", ls="--", lw=1.0, label="clearance")
    ax2.axhline(0.0, color="k", lw=0.8)
    ax2.set_xlabel("row / last row")
    ax2.set_ylabel("closest robot-ball distance (mm)")
    ax2.legend(fontsize="small")

    out = Path(out_dir)
    files = [save(fig, out / "paths.png"), save(fig2, out / "clearance.png")]
    print(f"wrote {', '.join(str(f) for f in files)}")
    return plans


if __name__ == "__main__":
    main(*sys.argv[1:])
