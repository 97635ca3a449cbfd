"""Recorded experiences and run artifacts (DESIGN.md contracts)."""
