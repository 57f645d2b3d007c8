"""Smoke test of sclerp_qp.apps.bench.timing: a quick run writes a table whose figures hold."""

import json

import numpy as np
import pytest

from sclerp_qp import robots
from sclerp_qp.apps.bench import timing
from sclerp_qp.errors import InvalidInputError


def test_no_cases_is_an_error_not_an_empty_table(tmp_path):
    with pytest.raises(InvalidInputError, match="cases must be >= 1, got 0"):
        timing.run(out_dir=tmp_path, cases=0)
    assert not list(tmp_path.iterdir())


@pytest.mark.slow
def test_quick_run_writes_table(tmp_path, capsys):
    table = timing.run(out_dir=tmp_path, quick=True)
    md = (tmp_path / "bench_timing.md").read_text(encoding="utf-8")
    record = json.loads((tmp_path / "bench_timing.json").read_text(encoding="utf-8"))
    assert table in md and table in capsys.readouterr().out
    assert "`sclerp-qp bench timing --quick`" in md
    assert set(record["cases"]) == {
        f"{a}/{k}" for a in robots.BUNDLED for k in ("move", "sequence")
    }
    for cases in record["cases"].values():
        for case in cases:
            # Every trajectory keeps the limits by 1 ms finite differences and stays on the path.
            assert case["v"] <= 1.01 and case["a"] <= 1.05
            assert case["deviation"] <= 2e-3 + 1e-9
            assert case["ratio"] >= 1.0 - 1e-3
            if case["stops"] == 0:
                assert np.isfinite(case["ratio"])
