"""Benchmarks of gearsym against the alternatives (run with ``python -m benchmarks``); see docs/performance.md."""
