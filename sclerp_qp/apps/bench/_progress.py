"""The progress bar of a benchmark: tqdm on a terminal, a log line now and then elsewhere."""

from __future__ import annotations

import sys
import time

from tqdm import tqdm


class CaseBar:
    """Counts a benchmark's cases on stderr.

    On a terminal a tqdm bar advances with every case; elsewhere (a pipe, a log file, the
    tests) the bar is off and :meth:`log` prints a timestamped line instead.

    Args:
        name: The benchmark, e.g. ``"bench plan"``.
        total: The number of cases (steps) expected.
    """

    def __init__(self, name: str, total: int) -> None:
        self.name = name
        self._t0 = time.perf_counter()
        self._bar = tqdm(
            total=total, desc=name, unit="case", file=sys.stderr, disable=None, leave=True
        )

    @property
    def enabled(self) -> bool:
        """True if the bar is drawn (stderr is a terminal)."""
        return not self._bar.disable

    def step(self, where: str, n: int = 1) -> None:
        """Count ``n`` cases done, ``where`` shown beside the bar."""
        if self.enabled:
            self._bar.set_postfix_str(where, refresh=False)
            self._bar.update(n)

    def log(self, message: str) -> None:
        """A progress line, printed only when there is no bar."""
        if not self.enabled:
            elapsed = time.perf_counter() - self._t0
            print(f"[{self.name} {elapsed:7.1f} s] {message}", file=sys.stderr, flush=True)

    def close(self) -> None:
        """Close the bar."""
        self._bar.close()
