"""On-demand benchmarks (never part of the test suite). Run ``python -m benchmarks``."""
