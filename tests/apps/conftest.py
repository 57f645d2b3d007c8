"""Fixtures of the application tests."""

from __future__ import annotations

import pytest

from sclerp_qp.apps import plots

QUICK_DPI = 20
"""Resolution of the figures of :func:`quick_figures` (the product's is 110 dpi)."""


@pytest.fixture
def quick_figures(monkeypatch: pytest.MonkeyPatch) -> None:
    """Figures saved at :data:`QUICK_DPI` without the constrained layout.

    For tests of what a command writes and says, not of how its figures look: every figure is
    still built by the same code and written under its name, at a fraction of the drawing time
    (the figures' own tests, and ``test_cli``'s door run, keep the real ones).
    """
    save = plots.save

    def quick(fig, path, dpi: int = QUICK_DPI):
        fig.set_layout_engine("none")
        return save(fig, path, dpi=QUICK_DPI)

    monkeypatch.setattr(plots, "save", quick)
