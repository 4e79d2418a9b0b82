"""The limit-level time-step study (run.sh, then reduce.py; docs/performance.md)."""
