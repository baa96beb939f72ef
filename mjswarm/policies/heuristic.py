"""A LIDAR-only heuristic: what a hand-written controller does with exactly the learner's observation.

Per rover, from its three LIDAR channels (agents | targets | obstacles) alone:

- a target in sight: drive to the nearest one (onto its estimated centre when within reach);
- otherwise explore: keep a heading (one per rover, persistent, so rovers sweep instead of
  dithering), pushed away from the rovers it sees so the swarm spreads out;
- either way, avoid rocks and walls: a move whose beams show an obstacle closer than the move plus
  the rover's radius turns to the nearest clear beam (an exploring rover keeps that new heading).

It is stateless across episodes apart from the headings (seeded), and never reads the environment.
"""

from __future__ import annotations

import numpy as np

from mjswarm.envs.config import EnvConfig
from mjswarm.envs.core import Observation
from mjswarm.sensing.lidar import beam_directions

SPREAD_WEIGHT = 1.5
"""How strongly seen rovers push an exploring rover away, relative to its own heading."""
CLEARANCE = 0.3
"""Extra margin (m) beyond the rover radius that a move keeps from the nearest obstacle hit."""


class HeuristicPolicy:
    """Nearest seen target, else spread-out exploration; obstacle avoidance on the obstacle channel."""

    def __init__(self, env_cfg: EnvConfig, seed: int = 0) -> None:
        self.cfg = env_cfg
        self.dirs = beam_directions(env_cfg.lidar_beams)  # [B, 2]
        self.rng = np.random.default_rng(seed)
        self.heading: np.ndarray | None = None  # [E, N] radians

    def act(self, obs: Observation, deterministic: bool = True) -> np.ndarray:
        """Actions [E, N, 2] from ``obs.lidar`` alone."""
        cfg, b = self.cfg, self.cfg.lidar_beams
        e, n = obs.lidar.shape[:2]
        if self.heading is None or self.heading.shape != (e, n):
            self.heading = self.rng.uniform(-np.pi, np.pi, (e, n))
        lidar = obs.lidar.astype(np.float64)
        agents, targets, rocks = (lidar[..., k * b:(k + 1) * b] * cfg.lidar_range for k in range(3))
        seen = lidar[..., b:2 * b].min(-1) < 1.0  # [E, N] a target in range
        nearest = targets.argmin(-1)
        # Seek: the target's centre lies one target radius beyond the beam's hit on its disc.
        seek_dist = np.take_along_axis(targets, nearest[..., None], -1)[..., 0] + cfg.target_radius
        seek = self.dirs[nearest] * seek_dist[..., None]
        # Explore: the rover's heading plus a push away from the rovers it sees (closer pushes harder).
        closeness = np.where(agents < cfg.lidar_range, 1.0 - agents / cfg.lidar_range, 0.0)  # [E, N, B]
        push = -(closeness[..., None] * self.dirs).sum(-2)
        own = np.stack([np.cos(self.heading), np.sin(self.heading)], -1)
        explore = own + SPREAD_WEIGHT * push
        want = np.where(seen[..., None], seek, explore * (2 * cfg.max_action))
        move, turned = self._avoid(want, rocks, agents)
        exploring_turned = turned & ~seen
        self.heading = np.where(exploring_turned | ~seen, np.arctan2(move[..., 1], move[..., 0]), self.heading)
        return move.astype(np.float32)

    def _avoid(self, want: np.ndarray, rocks: np.ndarray, agents: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(moves [E, N, 2] clipped to max_action, turned [E, N]): ``want`` or, where it would end near a seen
        obstacle or rover point, the clear full move along the beam nearest to its direction."""
        cfg, b = self.cfg, self.cfg.lidar_beams
        m = cfg.max_action
        step = np.clip(want, -m, m)
        # Where the beams hit rocks, walls and rovers, relative to the rover (far away where nothing was hit):
        # a move must not end on a rock (cancelled) nor on a rover's disc (a collision).
        seen = np.concatenate([rocks, agents], -1)  # [E, N, 2B]
        dirs = np.concatenate([self.dirs, self.dirs])
        hits = np.where((seen < cfg.lidar_range)[..., None], seen[..., None] * dirs, np.inf)  # [E, N, 2B, 2]
        need = cfg.rover_radius + CLEARANCE

        def near_hit(moves: np.ndarray) -> np.ndarray:
            """moves [E, N, C, 2] -> [E, N, C] bool: the end disc (plus clearance) covers a seen hit point."""
            gap = hits[:, :, None, :, :] - moves[:, :, :, None, :]  # [E, N, C, B, 2]
            return (np.einsum("encbk,encbk->encb", gap, gap) < need * need).any(-1)

        blocked = near_hit(step[:, :, None])[..., 0]
        candidates = np.clip(self.dirs * np.sqrt(2) * m, -m, m)  # [B, 2] full moves along each beam
        clear = ~near_hit(np.broadcast_to(candidates, (*rocks.shape[:2], b, 2)))  # [E, N, B]
        angle = np.arctan2(want[..., 1], want[..., 0])
        beam = np.rint(angle / (2 * np.pi / b)).astype(np.int64) % b
        offset = (np.arange(b) - beam[..., None] + b // 2) % b - b // 2  # beams away from the wanted one
        alt = np.where(clear, np.abs(offset), b + 1).argmin(-1)
        any_clear = clear.any(-1)
        turned = blocked & any_clear
        move = np.where(turned[..., None], candidates[alt], step)
        # Nowhere clear: back away from the nearest obstacle.
        cornered = blocked & ~any_clear
        away = -self.dirs[rocks.argmin(-1)] * m
        move = np.where(cornered[..., None], away, move)
        return move, turned | cornered
