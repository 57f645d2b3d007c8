"""Open the hinged door with Baxter: three ScLERP moves, each step a QP with hard joint limits.

Run ``python examples/door_opening.py [OUT]``; writes CSVs, figures and a summary into
``out/examples/door_opening/`` (or OUT; ``results/examples/door_opening`` holds the committed ones).
``sclerp-qp door --task hinge`` does the same and more.
"""

from __future__ import annotations

import sys

import numpy as np

import sclerp_qp
from sclerp_qp import robots
from sclerp_qp.apps import output
from sclerp_qp.apps.door import hinge_task
from sclerp_qp.apps.door_scene import default_scene
from sclerp_qp.apps.folder import prepare_out_dir


def main(out_dir: str = "out/examples/door_opening") -> dict:
    arm = robots.baxter()
    scene = default_scene(arm)  # scenes/baxter_door.xml: the leaf on door_hinge, the knob
    task = hinge_task(np.radians(22.5), scene=scene)  # the handle's poses on the turning leaf
    plans = sclerp_qp.plan_sequence(arm, task.q_start, task.goals, method="qp")

    for move, plan in zip(task.move_names, plans, strict=True):
        line = f"{move:<9} {plan.status!s:<8} {plan.rows:>4} rows"
        if move != "approach":  # the hand holds the handle: play the rows with the door fitted
            line += f", hand-to-handle {1e3 * scene.handle_gap(plan.q).position:.3f} mm"
        print(line)

    out = prepare_out_dir(out_dir)
    results = {"qp": plans}
    summaries = output.write_paths(out, arm.names, task.move_names, results)
    output.write_figures(out, arm, task.move_names, results, "hinged door")
    output.write_summary(out, summaries, task=task.name)
    print(output.format_table(summaries))
    return results


if __name__ == "__main__":
    main(*sys.argv[1:])
