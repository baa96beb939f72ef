"""Rules every scenario shares: rover-rover contacts by centre distance.

Backends decide where rovers end up and which moves hit a rock or wall; scenarios
(``mjswarm/scenarios``) turn positions into progress, rewards and metrics: target collection lives in
``mjswarm/scenarios/exploration.py``, Eq. 7 in ``mjswarm/scenarios/sharing.py``.
"""

from __future__ import annotations

import numpy as np

__all__ = ["agent_contacts"]


def agent_contacts(positions: np.ndarray, collision_radius: float) -> tuple[np.ndarray, np.ndarray]:
    """Rover-rover contacts by centre distance: (flag per rover [E, N], touching pairs [E])."""
    diff = positions[:, :, None, :] - positions[:, None, :, :]
    d2 = np.einsum("eijk,eijk->eij", diff, diff)
    n = positions.shape[1]
    touch = (d2 <= collision_radius * collision_radius) & ~np.eye(n, dtype=bool)[None]
    return touch.any(axis=2), np.triu(touch, k=1).sum(axis=(1, 2))
