"""Who watches a run: the observer interface, the MCAP recorder, the in-memory recorder, run
statistics, progress and log printing."""
