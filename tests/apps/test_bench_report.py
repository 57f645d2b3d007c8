"""The benchmark report writer: both files, whole, in a folder it creates."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from sclerp_qp.apps.atomic import TEMP_MARK
from sclerp_qp.apps.bench import _report


def test_writes_markdown_and_json_into_a_new_folder(tmp_path: Path) -> None:
    out = tmp_path / "new" / "results"
    path = _report.write_report(out, "bench_x", "# x → y\n", json.dumps({"a": 1}) + "\n")
    assert path == out / "bench_x.md"
    assert path.read_text(encoding="utf-8") == "# x → y\n"
    assert json.loads((out / "bench_x.json").read_text(encoding="utf-8")) == {"a": 1}
    assert not [p for p in out.iterdir() if TEMP_MARK in p.name]


def test_without_json_only_the_markdown_is_written(tmp_path: Path) -> None:
    _report.write_report(tmp_path, "bench_y", "table\n", None)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["bench_y.md"]


def test_a_failed_json_write_leaves_the_old_record_whole(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    _report.write_report(tmp_path, "bench_z", "old\n", '{"old": true}\n')
    original = Path.write_text

    def fail_on_json(self: Path, text: str, **kwargs: object) -> int:
        if self.suffix == ".json":
            raise KeyboardInterrupt
        return original(self, text, **kwargs)

    monkeypatch.setattr(Path, "write_text", fail_on_json)
    with pytest.raises(KeyboardInterrupt):
        _report.write_report(tmp_path, "bench_z", "new\n", '{"new": true}\n')
    assert (tmp_path / "bench_z.json").read_text(encoding="utf-8") == '{"old": true}\n'
    assert not [p for p in tmp_path.iterdir() if TEMP_MARK in p.name]
