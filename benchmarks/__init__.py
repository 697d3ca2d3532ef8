"""Benchmarks that are not part of the installed package: measurements that decide a design, each runnable as
``python -m benchmarks.<name>`` from a checkout (docs/benchmarks.md)."""
