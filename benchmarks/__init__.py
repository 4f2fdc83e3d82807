"""flexhub benchmarks: run with ``python -m benchmarks``."""
