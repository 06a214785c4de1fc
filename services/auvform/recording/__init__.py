"""The run log (MCAP): RunLogWriter and read_run_info (run_log), topics and schemas, the live view (live)."""
