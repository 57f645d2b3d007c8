"""Smoke test of sclerp_qp.apps.bench.step: a quick run writes a table; RowQP agrees with mink."""

import json

from sclerp_qp.apps.bench import step


def test_quick_run_writes_table_and_rowqp_agrees_with_mink(tmp_path, capsys):
    table = step.run(out_dir=tmp_path, quick=True)
    md = (tmp_path / "bench_step.md").read_text(encoding="utf-8")
    record = json.loads((tmp_path / "bench_step.json").read_text(encoding="utf-8"))
    assert table in md and table in capsys.readouterr().out
    assert record["quick"] is True and record["command"] == "sclerp-qp bench step --quick"
    rows = record["rows"]
    assert {r["arm"] for r in rows} == {"baxter", "panda", "ur5e", "scara"}
    assert len(rows) == 4 * 5
    compared = [r for r in rows if r["max_deviation"] is not None]
    assert len(compared) == 4 * 2 and all(r["max_deviation"] < 1e-9 for r in compared)
    assert all(0.0 < r["best_us_per_row"] <= r["us_per_row"] for r in rows)
