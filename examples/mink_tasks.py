"""Your own mink limits in the planner: the hinged door opened by a slowed, elbow-capped Baxter.

Two limits that only mink's vocabulary makes easy to state, added to every row's QP:

- ``mink.VelocityLimit(robot.model, {"s0": 0.005, "s1": 0.005})``: the shoulder moves at most
  5 mrad a row (a row is one time unit, ``dt = 1``);
- ``ElbowBelow`` (a ``mink.Limit`` subclass written here): the elbow, the point on joint e1's
  axis, stays below a shelf at ``z = 0.40 m``: ``z + J_z v <= z_max`` with ``J_z`` the z row of
  the point's translational Jacobian.

The hand still follows the handle's screws (the arm's seventh joint gives the room), every row keeps
both limits, and the figure shows the shoulder's step and the elbow's height per row with and
without them. Run ``python examples/mink_tasks.py [OUT]``; writes ``mink_tasks.png`` and the CSVs
into ``out/examples/mink_tasks/`` (or OUT; ``results/examples/mink_tasks`` holds the committed
ones).
"""

from __future__ import annotations

import sys
from pathlib import Path

import mink
import mujoco
import numpy as np
from matplotlib.figure import Figure

import sclerp_qp as sq
from sclerp_qp.apps import output
from sclerp_qp.apps.door import hinge_task
from sclerp_qp.apps.door_scene import default_scene
from sclerp_qp.apps.folder import prepare_out_dir

SHOULDER_STEP = 0.005
"""rad a row for s0 and s1."""

SHELF = 0.40
"""The elbow stays below this height (m, base frame)."""


class ElbowBelow(mink.Limit):
    """The point on a joint's axis stays below ``z_max``: ``J_z v <= z_max - z`` (dt = 1)."""

    def __init__(self, model: mujoco.MjModel, joint: str, z_max: float) -> None:
        self.model = model
        self.joint = model.joint(joint).id
        self.body = int(model.jnt_bodyid[self.joint])
        self.z_max = z_max
        self._jacp = np.zeros((3, model.nv))

    def height(self, data: mujoco.MjData) -> float:
        """The point's height (m) in ``data``, kinematics done."""
        return float(data.xanchor[self.joint][2])

    def compute_qp_inequalities(self, configuration: mink.Configuration, dt: float):
        data = configuration.data
        point = data.xanchor[self.joint].copy()
        mujoco.mj_jac(self.model, data, self._jacp, None, point, self.body)
        G = self._jacp[2:3] * dt
        h = np.array([self.z_max - point[2]])
        return mink.Constraint(G=G, h=h)


def main(out_dir: str = "out/examples/mink_tasks") -> dict:
    arm = sq.robots.baxter()
    task = hinge_task(np.radians(22.5), scene=default_scene(arm))
    slow = mink.VelocityLimit(arm.model, {"s0": SHOULDER_STEP, "s1": SHOULDER_STEP})
    shelf = ElbowBelow(arm.model, "e1", SHELF)
    results = {
        "free": sq.plan_sequence(arm, task.q_start, task.goals),
        "limited": sq.plan_sequence(arm, task.q_start, task.goals, limits=[slow, shelf]),
    }
    data = mujoco.MjData(arm.model)

    def elbow(q: np.ndarray) -> float:
        data.qpos[:] = q
        mujoco.mj_kinematics(arm.model, data)
        return shelf.height(data)

    curves = {}
    for name, plans in results.items():
        q = np.vstack([p.q for p in plans])
        steps = np.abs(np.diff(q[:, :2], axis=0)).max(axis=1)
        curves[name] = (steps, np.array([elbow(row) for row in q]))
        print(
            f"{name:<8} {', '.join(str(p.status) for p in plans)}; rows {len(q)}, shoulder step "
            f"<= {steps.max() * 1e3:.2f} mrad, elbow <= {curves[name][1].max():.3f} m, hand "
            f"off the screws <= {max(p.max_deviation_position for p in plans) * 1e3:.2f} mm"
        )

    out = prepare_out_dir(out_dir)
    summaries = output.write_paths(out, arm.names, task.move_names, {"qp": results["limited"]})
    output.write_summary(out, summaries, task="hinge, shoulder slowed, elbow below a shelf")
    _figure(curves).savefig(Path(out) / "mink_tasks.png", dpi=120)
    return results


def _figure(curves: dict) -> Figure:
    fig = Figure(figsize=(9, 3.6), layout="constrained")
    ax_step, ax_z = fig.subplots(1, 2)
    for name, (steps, z) in curves.items():
        ax_step.plot(steps * 1e3, label=name)
        ax_z.plot(z, label=name)
    ax_step.axhline(SHOULDER_STEP * 1e3, color="k", ls="--", lw=0.8, label="VelocityLimit")
    ax_z.axhline(SHELF, color="k", ls="--", lw=0.8, label="ElbowBelow")
    ax_step.set(xlabel="row", ylabel="shoulder step, max of s0, s1 (mrad)")
    ax_z.set(xlabel="row", ylabel="elbow height (m)")
    ax_step.legend()
    ax_z.legend()
    fig.suptitle("Hinged door, three moves: the user's mink limits on every row")
    return fig


if __name__ == "__main__":
    main(*sys.argv[1:])
