"""The benchmarks in parallel: bench plan's figures do not depend on the workers; bench batch."""

from __future__ import annotations

import json

import pytest

from sclerp_qp import robots
from sclerp_qp.apps.bench import batch as bench_batch
from sclerp_qp.apps.bench import cases, runners
from sclerp_qp.apps.cli import main
from sclerp_qp.errors import InvalidInputError

TIMES = {"ms_median", "time_ratio"}


def _figures(record: dict) -> tuple[list, list]:
    summary = [{k: v for k, v in s.items() if k not in TIMES} for s in record["summary"]]
    failures = [{k: v for k, v in f.items() if k != "seconds"} for f in record["failures"]]
    return summary, failures


@pytest.mark.slow
def test_bench_plan_on_two_workers_writes_the_figures_of_one(tmp_path, monkeypatch) -> None:
    arms = {name: robots.BUNDLED[name] for name in ("baxter", "scara")}  # two arms: CI time
    monkeypatch.setattr(robots, "BUNDLED", arms)
    one, two = tmp_path / "one", tmp_path / "two"
    assert main(["bench", "plan", "--out", str(one), "--cases", "1", "--quick"]) == 0
    argv = ["bench", "plan", "--out", str(two), "--cases", "1", "--quick", "--workers", "2"]
    assert main(argv) == 0
    serial = json.loads((one / "benchmark.json").read_text())
    parallel = json.loads((two / "benchmark.json").read_text())
    assert (serial["backend"], serial["workers"]) == ("serial", 1)
    assert (parallel["backend"], parallel["workers"]) == ("process", 2)
    assert parallel["command"].endswith("--workers 2 --backend process")
    assert _figures(serial) == _figures(parallel)
    assert len(serial["summary"]) == len(arms) * len(cases.SETS) * len(runners.COLUMNS)
    assert "backend process, 2 worker(s)" in (two / "benchmark.md").read_text()


@pytest.mark.parametrize(
    ("argv", "message"),
    [(["--workers", "0"], "must be >= 1"), (["--backend", "threads"], "invalid choice")],
)
def test_bench_plan_refuses_bad_batch_options(argv, message, capsys) -> None:
    with pytest.raises(SystemExit) as exit_:
        main(["bench", "plan", "--cases", "1", "--quick", *argv])
    assert exit_.value.code == 2 and message in capsys.readouterr().err


def test_bench_plan_refuses_an_address_without_ray(capsys) -> None:
    assert main(["bench", "plan", "--cases", "1", "--quick", "--address", "auto"]) == 2
    assert "needs backend='ray'" in capsys.readouterr().err


@pytest.mark.slow
def test_bench_batch_quick_without_ray(tmp_path, monkeypatch) -> None:
    monkeypatch.setattr(bench_batch, "_start_ray", lambda: (None, None))
    monkeypatch.setattr(bench_batch, "WORKERS", (2,))
    table = bench_batch.run(out_dir=tmp_path, quick=True)
    lines = table.splitlines()
    assert lines[0].startswith("| backend | workers | jobs |")
    assert [line.split(" | ")[:2] for line in lines[2:]] == [["| serial", "1"], ["| process", "2"]]
    assert all(line.endswith("| yes |") for line in lines[2:])
    again = lines[0].split(" | ").index("again, pool kept (s)")
    assert lines[2].split(" | ")[again] == "—"
    assert float(lines[3].split(" | ")[again]) > 0.0  # the process pool's second call
    text = (tmp_path / "bench_batch.md").read_text()
    assert table in text and "Ray is not installed" in text and "shared" in text
    assert "the robot (once per worker" in text


def test_bench_batch_needs_two_cases() -> None:
    with pytest.raises(InvalidInputError, match="cases must be >= 2"):
        bench_batch.run(cases=1)
