"""Plan for your own arm, given as a screw description (Lynch & Park's product of exponentials).

The arm is the UR5 of Modern Robotics, Example 4.5: screw axes ω_i through points q_i in the base
frame at q = 0, and the home pose M. Run ``python examples/custom_robot.py [OUT]``; writes into
``out/examples/custom_robot/`` (or OUT; ``results/examples/custom_robot`` holds the committed ones).
The same description in a JSON or TOML file works with ``sclerp-qp plan --robot arm.json ...``.
"""

from __future__ import annotations

import sys

import numpy as np

import sclerp_qp
from sclerp_qp.apps import output
from sclerp_qp.apps.folder import prepare_out_dir

W1, W2, L1, L2, H1, H2 = 0.109, 0.082, 0.425, 0.392, 0.089, 0.095  # metres

ARM = sclerp_qp.Robot.from_screws(
    axes=[(0, 0, 1), (0, 1, 0), (0, 1, 0), (0, 1, 0), (0, 0, -1), (0, 1, 0)],
    points=[
        (0, 0, 0),
        (0, 0, H1),
        (L1, 0, H1),
        (L1 + L2, 0, H1),
        (L1 + L2, W1, 0),
        (L1 + L2, 0, H1 - H2),
    ],
    home=[[-1, 0, 0, L1 + L2], [0, 0, 1, W1 + W2], [0, 1, 0, H1 - H2], [0, 0, 0, 1]],
    lower=[-np.pi, -np.pi, -2.8, -np.pi, -np.pi, -np.pi],
    upper=[np.pi, 0.2, 2.8, np.pi, np.pi, np.pi],
    names=["shoulder_pan", "shoulder_lift", "elbow", "wrist_1", "wrist_2", "wrist_3"],
    velocity_limits=[3.15] * 6,
)


def main(out_dir: str = "out/examples/custom_robot") -> dict:
    q_start = np.array([0.0, -0.6, 1.2, -0.6, 0.4, 0.0])
    # Two goals the arm can reach: the poses of two known configurations.
    goals = [ARM.fk([0.8, -0.9, 1.4, -0.3, 0.9, 0.5]), ARM.fk([-0.5, -1.2, 1.0, 0.4, 1.2, -0.6])]
    moves = ("goal1", "goal2")
    results = {m: sclerp_qp.plan_sequence(ARM, q_start, goals, method=m) for m in ("pinv", "qp")}
    out = prepare_out_dir(out_dir)
    summaries = output.write_paths(out, ARM.names, moves, results)
    output.write_figures(out, ARM, moves, results, "UR5 from screws")
    output.write_summary(out, summaries, robot="UR5 (Modern Robotics, Example 4.5)")
    print(output.format_table(summaries))
    return results


if __name__ == "__main__":
    main(*sys.argv[1:])
