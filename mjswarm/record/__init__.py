"""Recording: videos, MCAP logs, plots."""
