"""mjswarm: a physics-grounded MuJoCo rover-swarm benchmark for multi-agent RL."""

__version__ = "0.1.0"
