"""Rules every scenario shares: rover-rover contacts by centre distance.

Backends decide where rovers end up and which moves hit a rock or wall; scenarios
(``mjswarm/scenarios``) turn positions into progress, rewards and metrics: target collection lives in
``mjswarm/scenarios/exploration.py``, Eq. 7 in ``mjswarm/scenarios/sharing.py``.
"""

from __future__ import annotations

import numpy as np

from mjswarm.arrays import namespace

__all__ = ["agent_contacts"]


def agent_contacts(positions: np.ndarray, collision_radius: float) -> tuple[np.ndarray, np.ndarray]:
    """Rover-rover contacts by centre distance: (flag per rover [E, N], touching pairs [E] int64). NumPy arrays
    or any array API library's (``mjswarm.arrays``)."""
    xp = namespace(positions)
    dx = positions[:, :, None, 0] - positions[:, None, :, 0]
    dy = positions[:, :, None, 1] - positions[:, None, :, 1]
    n = positions.shape[1]
    device = getattr(positions, "device", None)
    rovers = xp.arange(n, device=device)
    touch = (dx * dx + dy * dy <= collision_radius * collision_radius) & (rovers[:, None] != rovers[None, :])[None]
    above = rovers[:, None] < rovers[None, :]  # each pair once
    return xp.any(touch, axis=2), xp.sum(touch & above[None], axis=(1, 2), dtype=xp.int64)
