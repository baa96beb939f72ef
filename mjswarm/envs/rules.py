"""Task rules both backends share: target collection and credit, collisions, rewards.

Backends decide where rovers end up and which moves hit a rock or wall; everything that
turns positions into rewards and metrics lives here, once.
"""

from __future__ import annotations

import numpy as np

REWARD_TYPES = ("local", "mixed", "global")


def collect_targets(
    positions: np.ndarray, targets: np.ndarray, alive: np.ndarray, radius: float
) -> tuple[np.ndarray, np.ndarray]:
    """Targets collected this step and who gets the credit.

    positions [E, N, 2], targets [E, T, 2], alive [E, T]. A target is collected when a rover
    ends the step closer than ``radius``; it goes to the nearest such rover (lowest index on
    ties). Returns (found [E, N] int, collected [E, T] bool).
    """
    e, n, _ = positions.shape
    found = np.zeros((e, n), dtype=np.int64)
    if targets.shape[1] == 0:
        return found, np.zeros_like(alive)
    dx = positions[:, :, None, 0] - targets[:, None, :, 0]
    dy = positions[:, :, None, 1] - targets[:, None, :, 1]
    d2 = dx * dx + dy * dy  # [E, N, T]
    within = (d2 < radius * radius) & alive[:, None, :]
    collected = within.any(axis=1)
    winner = np.argmin(np.where(within, d2, np.inf), axis=1)  # first minimum = lowest index
    ei, ti = np.nonzero(collected)
    np.add.at(found, (ei, winner[ei, ti]), 1)
    return found, collected


def agent_contacts(positions: np.ndarray, collision_radius: float) -> tuple[np.ndarray, np.ndarray]:
    """Rover-rover contacts by centre distance: (flag per rover [E, N], touching pairs [E])."""
    diff = positions[:, :, None, :] - positions[:, None, :, :]
    d2 = np.einsum("eijk,eijk->eij", diff, diff)
    n = positions.shape[1]
    touch = (d2 <= collision_radius * collision_radius) & ~np.eye(n, dtype=bool)[None]
    return touch.any(axis=2), np.triu(touch, k=1).sum(axis=(1, 2))


def rewards(
    found: np.ndarray, collided: np.ndarray, reward_type: str, collision_weight: float, mixed_weight: float
) -> np.ndarray:
    """Thesis Eq. 7 for every rover: [E, N] float32. The collision penalty is always individual."""
    found = found.astype(np.float32)
    penalty = collision_weight * collided.astype(np.float32)
    team = found.sum(axis=1, keepdims=True)
    if reward_type == "local":
        gain = found
    elif reward_type == "mixed":
        gain = found + mixed_weight * team
    elif reward_type == "global":
        gain = np.broadcast_to(team, found.shape)
    else:
        raise ValueError(f"env.reward_type: {reward_type!r} is not one of {list(REWARD_TYPES)}")
    return (gain - penalty).astype(np.float32)
