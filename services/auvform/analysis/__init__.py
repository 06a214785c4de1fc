"""Analysis of a run log: load_run (load), metrics, plots, CSV tables and the `analyze` report."""
