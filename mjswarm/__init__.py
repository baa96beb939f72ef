"""mjswarm: a physics-grounded MuJoCo rover-swarm benchmark for multi-agent RL."""

__version__ = "0.1.0"


def _register_gymnasium() -> None:
    try:
        from mjswarm.gym_env import register
    except ImportError:  # gymnasium is a dependency; tolerate partial installs
        return
    register()


_register_gymnasium()
