"""A static site of simulated scenarios (``reports/browser``): an index of every evaluated run and
a page per scenario that replays the closed loop, opened from the file system with no server."""
