"""Levers on the limit search itself (docs/performance.md, "A warm-started bracket")."""
