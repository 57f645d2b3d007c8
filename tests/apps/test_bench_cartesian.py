"""bench cartesian's quick run: the report's files, and what its rows claim checked."""

from __future__ import annotations

import json

import pytest

from sclerp_qp.apps.bench import cartesian


@pytest.mark.slow
def test_a_quick_run_writes_its_report_and_claims_no_false_success(tmp_path):
    cartesian.run(out_dir=tmp_path, quick=True)
    record = json.loads((tmp_path / "bench_cartesian.json").read_text())
    markdown = (tmp_path / "bench_cartesian.md").read_text()
    assert "## TORM" in markdown and "False successes: 0." in markdown
    ours = [r for r in record["torm"] + record["own"] if r["planner"] == "plan_path"]
    assert ours and all(r["valid"] for r in ours if r["success"])
    at_zero = [r for r in record["torm"] if "clearance 0 mm" in r["problem"]]
    assert len(at_zero) == 6  # three problems, both planners
    assert all(r["valid"] for r in at_zero if r["planner"] == "plan_path")
    for r in ours:  # a failure names its waypoint
        assert r["success"] or "waypoint" in r["status"]
