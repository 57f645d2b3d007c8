"""Writing a benchmark's report: its markdown and, beside it, its JSON record."""

from __future__ import annotations

from pathlib import Path

from ..atomic import atomic_path


def write_report(out_dir: str | Path, stem: str, markdown: str, json_text: str | None) -> Path:
    """Write ``<stem>.md`` and then ``<stem>.json`` (if given) in ``out_dir``, each atomically.

    The folder is created if needed. An interrupted run leaves each file whole, old or new; the
    JSON record is written last, so a new one always comes with its new markdown.

    Returns:
        The markdown file's path.
    """
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    written = [(out / f"{stem}.md", markdown)]
    if json_text is not None:
        written.append((out / f"{stem}.json", json_text))
    for path, text in written:
        with atomic_path(path) as temp:
            temp.write_text(text, encoding="utf-8")
    return out / f"{stem}.md"
