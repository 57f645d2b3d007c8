"""The markdown table every benchmark prints and writes."""

from __future__ import annotations

from collections.abc import Iterable, Sequence


def markdown_table(
    columns: Sequence[str], rows: Iterable[Sequence[str]], text_columns: int = 3
) -> str:
    """A markdown table: the first ``text_columns`` columns left-aligned, numbers right-aligned."""
    align = ("---" if i < text_columns else "---:" for i in range(len(columns)))
    lines = ["| " + " | ".join(columns) + " |", "|" + "|".join(align) + "|"]
    lines += ["| " + " | ".join(cells) + " |" for cells in rows]
    return "\n".join(lines)
