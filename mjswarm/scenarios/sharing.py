"""How a step's progress becomes every rover's reward: thesis Eq. 7, shared by the scenarios.

A scenario measures progress per rover (targets it collected, ground it newly covered); the
env's ``reward_type`` decides how much of the team's progress each rover is paid for. The
collision penalty is always individual.
"""

from __future__ import annotations

import numpy as np

from mjswarm.arrays import namespace

REWARD_TYPES = ("local", "mixed", "global")


def rewards(
    found: np.ndarray, collided: np.ndarray, reward_type: str, collision_weight: float, mixed_weight: float
) -> np.ndarray:
    """Thesis Eq. 7 for every rover: [E, N] float32. The collision penalty is always individual. NumPy arrays or
    any array API library's (``mjswarm.arrays``)."""
    xp = namespace(found, collided)
    found = xp.astype(found, xp.float32)
    penalty = collision_weight * xp.astype(collided, xp.float32)
    team = xp.sum(found, axis=1, keepdims=True)
    if reward_type == "local":
        gain = found
    elif reward_type == "mixed":
        gain = found + mixed_weight * team
    elif reward_type == "global":
        gain = xp.broadcast_to(team, found.shape)
    else:
        raise ValueError(f"env.reward_type: {reward_type!r} is not one of {list(REWARD_TYPES)}")
    return xp.astype(gain - penalty, xp.float32)
