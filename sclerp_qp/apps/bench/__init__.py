"""Benchmarks: each prints a table and writes it to ``out/`` (``--out results`` for the committed
tables)."""
