"""A slow step of a command, shown on stderr: a tqdm bar on a terminal, else a line before and
after with the time it took."""

from __future__ import annotations

import sys
import threading
import time
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from ..planning.options import Progress


@contextmanager
def stage(message: str, bar: bool = False) -> Iterator[Callable[[Progress], None] | None]:
    """Show ``message`` on stderr while the block runs, then the time it took (or that it was
    interrupted or failed after that time).

    On a terminal the elapsed time ticks every half second; otherwise one line before and one
    after. With ``bar`` on a terminal a tqdm progress bar is shown instead and the block gets a
    callback to feed it (``plan(..., progress=...)``); elsewhere it gets None.
    """
    if bar:
        from tqdm import tqdm

        meter = tqdm(
            total=100,
            desc=f"  {message}",
            file=sys.stderr,
            disable=None,  # only on a terminal: tests and pipes stay clean
            bar_format="{desc}: {percentage:3.0f}%|{bar}| {elapsed}{postfix}",
            leave=True,
        )
        if not meter.disable:

            def report(progress: Progress) -> None:
                meter.n = round(100.0 * min(max(progress.fraction, 0.0), 1.0), 1)
                meter.set_postfix_str(progress.stage, refresh=False)
                meter.update(0)

            with meter:
                yield report
            return
        meter.close()
    t0 = time.perf_counter()
    tty = sys.stderr.isatty()
    done = threading.Event()

    def tick() -> None:
        while not done.wait(0.5):
            print(f"\r  {message} ... {time.perf_counter() - t0:.1f} s", end="", file=sys.stderr)

    print(f"  {message} ...", end="" if tty else "\n", file=sys.stderr, flush=True)
    ticker = threading.Thread(target=tick, daemon=True) if tty else None
    if ticker:
        ticker.start()
    outcome = "done in"
    try:
        yield None
    except KeyboardInterrupt:
        outcome = "interrupted after"
        raise
    except BaseException:
        outcome = "failed after"
        raise
    finally:
        done.set()
        if ticker:
            ticker.join()
        seconds = time.perf_counter() - t0
        lead = f"\r  {message} ... " if tty else "  "
        print(f"{lead}{outcome} {seconds:.1f} s", file=sys.stderr, flush=True)
