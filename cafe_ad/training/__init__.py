"""Training of the CAFE-AD / PLUTO planner variants (CAFE-AD method §3c, §4)."""
