"""The seed's pseudo-inverse iteration against the QP on the seed's own door task.

Run ``python examples/compare_pinv_qp.py [OUT]``; writes ``comparison.png`` and the CSVs into
``out/examples/compare_pinv_qp/`` (or OUT; ``results/examples/compare_pinv_qp`` holds the committed
ones). pinv reaches every goal but leaves the joint limits (it drives e1 far below -0.05 rad); qp
reaches them inside the limits.
"""

from __future__ import annotations

import sys

import sclerp_qp
from sclerp_qp import robots
from sclerp_qp.apps import output, plots
from sclerp_qp.apps.door import seed_task
from sclerp_qp.apps.folder import prepare_out_dir


def main(out_dir: str = "out/examples/compare_pinv_qp") -> dict:
    arm = robots.baxter()
    task = seed_task()
    results = {
        method: sclerp_qp.plan_sequence(arm, task.q_start, task.goals, method=method)
        for method in ("pinv", "qp")
    }
    for method, plans in results.items():
        worst = max(plans, key=lambda p: p.max_limit_violation)
        joints = sorted({v.joint for p in plans for v in p.violations})
        reached = sum(p.status in ("reached", "joint_limits_violated") for p in plans)
        print(
            f"{method:<5} reached {reached}/{len(plans)},"
            f" largest limit violation {worst.max_limit_violation:.3f} rad"
            f" ({', '.join(joints) or 'none'}), largest deviation from the screw"
            f" {1e3 * max(p.max_deviation_position for p in plans):.1f} mm"
        )
    out = prepare_out_dir(out_dir)
    summaries = output.write_paths(out, arm.names, task.move_names, results)
    fig = plots.comparison_figure(arm, results, task.move_names, "seed door task: pinv against qp")
    plots.save(fig, out / "comparison.png")
    output.write_summary(out, summaries, task=task.name)
    return results


if __name__ == "__main__":
    main(*sys.argv[1:])
