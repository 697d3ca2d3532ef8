"""Experiments, metrics, plots and the report against the paper (reads results files; draws from them only)."""
