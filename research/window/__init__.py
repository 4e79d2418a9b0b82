"""The criterion-window study (run.sh, then reduce.py; docs/config.md)."""
