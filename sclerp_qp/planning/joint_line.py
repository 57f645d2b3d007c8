"""The straight joint-space line between two configurations, in rows within the step bound."""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray


def joint_line(
    q_a: NDArray, q_b: NDArray, step: NDArray, max_rows: int | None = None
) -> list[NDArray]:
    """Rows on the straight joint-space line from ``q_a`` to ``q_b``, each within ``step``.

    The rows end exactly at ``q_b`` and stay in the box spanned by ``q_a`` and ``q_b`` (so inside
    any limits both satisfy; ``q_a + (q_b - q_a) * s`` alone can land an ulp outside). With
    ``max_rows`` the line is cut after that many rows and does not reach ``q_b``.
    """
    k = max(1, int(np.ceil(np.max(np.abs(q_b - q_a) / step))))
    lo, hi = np.minimum(q_a, q_b), np.maximum(q_a, q_b)
    rows = [q_a.copy()]
    for i in range(1, min(k, max_rows if max_rows is not None else k) + 1):
        rows.append(q_b.copy() if i == k else np.clip(q_a + (q_b - q_a) * (i / k), lo, hi))
    return rows
