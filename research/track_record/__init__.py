"""The whole-record track record (issue 8): what it changes and that it round-trips."""
