"""Smoke test of sclerp_qp.apps.bench.screw: a quick run writes a table that agrees with mink."""

import json

import pytest

from sclerp_qp.apps.bench import screw


@pytest.mark.slow
def test_quick_run_writes_table(tmp_path, capsys):
    table = screw.run(out_dir=tmp_path, quick=True)
    md = (tmp_path / "bench_screw.md").read_text(encoding="utf-8")
    record = json.loads((tmp_path / "bench_screw.json").read_text(encoding="utf-8"))
    assert table in md and table in capsys.readouterr().out
    assert "`ScrewMotion.at(taus)`, 1000 tau" in table and "mink.SE3.interpolate" in table
    assert record["quick"] is True and record["batch"] == screw.BATCH
    assert record["max_deviation_from_mink"] < 1e-10
    rows = {row["method"]: row for row in record["rows"]}
    assert len(rows) == len(record["rows"]) == 7
    assert all(row["seconds_per_call"] > 0.0 for row in rows.values())
