"""The thesis's kinematic model, vectorised: a rover moves by its clipped action unless the
move would end with its disc overlapping a rock or crossing the map edge, in which case it
stays where it is. Rovers do not block each other."""

from __future__ import annotations

import numpy as np

from mjswarm.envs.core import GuidanceOutcome, SwarmEnv


class KinematicSwarmEnv(SwarmEnv):
    """Exact, loop-free implementation of the thesis dynamics over E x N rovers."""

    backend = "kinematic"

    def _apply_guidance(self, actions: np.ndarray) -> GuidanceOutcome:
        r = self.cfg.rover_radius
        w, h = self.map_size
        target = self.positions + actions
        off_map = (target[..., 0] < r) | (target[..., 0] > w - r) | (target[..., 1] < r) | (target[..., 1] > h - r)
        rocks = self.obstacles[:, None, :, :]  # [E, 1, K, 4]
        x = target[..., 0, None]
        y = target[..., 1, None]
        dx = np.maximum(np.maximum(rocks[..., 0] - x, 0.0), x - rocks[..., 2])
        dy = np.maximum(np.maximum(rocks[..., 1] - y, 0.0), y - rocks[..., 3])
        on_rock = ((dx * dx + dy * dy < r * r) & self.obstacles_valid[:, None, :]).any(axis=-1)
        cancelled = off_map | on_rock
        positions = np.where(cancelled[..., None], self.positions, target)
        return GuidanceOutcome(positions=positions, obstacle_contact=cancelled)
