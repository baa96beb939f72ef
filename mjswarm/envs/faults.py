"""Faults the thesis assumes away (its validation chapter: no failures or degradation of robots and perception,
accurate pose estimation), as settings of either backend (``env.faults``); all off by default.

- **Rover failure**: each step, every working rover fails with probability ``rover_failure_rate`` and stays
  failed for the rest of its episode: it stops (its guidance actions are replaced by zero: the kinematic rover
  stays, a MuJoCo rover's controller holds its position), its LIDAR goes dark (every channel reads 1.0,
  nothing in range), and the others carry on; it is still a body the others see and can hit.
- **Pose-estimate noise**: the rover's own position that its policy uses (the ``position`` feature and the
  egocentric coverage-memory bins, which the rover computes from where it believes it is) is off by Gaussian
  noise of ``pose_noise`` metres per axis, drawn afresh every step; the swarm's tracks (what the memory records)
  and the critic's inputs stay true.
- **LIDAR beam dropout**: each step, each beam is lost with probability ``beam_dropout``: all three of its
  channels read 1.0.

Draws come from one stream per environment (a child of the seed tree of ``reset``), so worker shards draw what
a serial environment draws, and a setting at zero draws nothing: results without faults are unchanged.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from mjswarm.typedconfig import require


@dataclass
class FaultConfig:
    """Robot and perception faults (all 0: none, the thesis's assumptions)."""

    rover_failure_rate: float = 0.0
    """Probability per step that a working rover fails for the rest of its episode (stops, LIDAR dark)."""
    pose_noise: float = 0.0
    """Std in metres, per axis, of the error of the rover's own position estimate that its policy sees."""
    beam_dropout: float = 0.0
    """Probability per step that a LIDAR beam is lost (its three channels read 1.0)."""

    def validate(self) -> None:
        require(0.0 <= self.rover_failure_rate < 1.0, "env.faults.rover_failure_rate",
                f"must lie in [0, 1), got {self.rover_failure_rate}")
        require(0.0 <= self.pose_noise <= 1e3, "env.faults.pose_noise",
                f"must lie in [0, 1000] metres, got {self.pose_noise}")
        require(0.0 <= self.beam_dropout <= 1.0, "env.faults.beam_dropout",
                f"must lie in [0, 1], got {self.beam_dropout}")

    @property
    def any(self) -> bool:
        return bool(self.rover_failure_rate or self.pose_noise or self.beam_dropout)


class FaultState:
    """Which rovers have failed, per environment, and the draws of every fault."""

    def __init__(self, cfg: FaultConfig, num_envs: int, num_agents: int, num_beams: int) -> None:
        self.cfg = cfg
        self.num_beams = num_beams
        self.failed = np.zeros((num_envs, num_agents), dtype=bool)
        self.rngs = [np.random.default_rng(s) for s in np.random.SeedSequence().spawn(num_envs)]

    def seed(self, seeds: list[np.random.SeedSequence]) -> None:
        self.rngs = [np.random.default_rng(s) for s in seeds]

    def reset(self, env_ids: np.ndarray) -> None:
        self.failed[env_ids] = False

    def actions(self, clipped: np.ndarray) -> np.ndarray:
        """The guidance actions the rovers execute: a failed rover's are zero."""
        if not self.failed.any():
            return clipped
        return np.where(self.failed[..., None], 0.0, clipped)

    def after_step(self) -> None:
        """Rovers that fail during this step (they act no more from the next one)."""
        rate = self.cfg.rover_failure_rate
        if rate <= 0:
            return
        for i, rng in enumerate(self.rngs):
            self.failed[i] |= rng.random(self.failed.shape[1]) < rate

    def believed_positions(self, positions: np.ndarray) -> np.ndarray:
        """[E, N, 2] where each rover believes it is (true positions without pose noise)."""
        sigma = self.cfg.pose_noise
        if sigma <= 0:
            return positions
        noise = np.stack([rng.normal(0.0, sigma, positions.shape[1:]) for rng in self.rngs])
        return positions + noise

    def degrade_lidar(self, lidar: np.ndarray) -> None:
        """Dark LIDAR of failed rovers and lost beams, in place on [E, N, 3 * B] encoded readings."""
        e, n, _ = lidar.shape
        beams = lidar.reshape(e, n, 3, self.num_beams)
        p = self.cfg.beam_dropout
        if p > 0:
            for i, rng in enumerate(self.rngs):
                lost = rng.random((n, self.num_beams)) < p
                beams[i].transpose(1, 0, 2)[:, lost] = 1.0
        lidar[self.failed] = 1.0

    def state_dict(self) -> dict:
        import torch

        return {"failed": torch.from_numpy(self.failed.copy()), "rngs": [r.bit_generator.state for r in self.rngs]}

    def load_state_dict(self, state: dict | None) -> None:
        """Restore ``state_dict``'s output; None (a state saved before faults existed): no rover has failed."""
        if state is None:
            self.failed[...] = False
            return
        self.failed = state["failed"].numpy().copy()
        for rng, saved in zip(self.rngs, state["rngs"], strict=True):
            rng.bit_generator.state = saved
