"""The ``algo`` and ``train`` sections of a config (owned by the learner)."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

from mjswarm.typedconfig import require


@dataclass
class AlgoConfig:
    """MAPPO / IPPO learner settings."""

    name: Literal["ippo", "mappo"] = "mappo"
    """ippo: critic on the rover's own LIDAR; mappo: critic on the global occupancy grid."""

    def validate(self) -> None:
        pass


@dataclass
class TrainConfig:
    """Run settings: budget, seed, device, output."""

    seed: int = 0
    """Seed of the environments and the networks."""
    device: Literal["cpu", "cuda", "auto"] = "auto"
    """Where the learner runs; auto picks CUDA when present."""

    def validate(self) -> None:
        require(self.seed >= 0, "train.seed", f"must be >= 0, got {self.seed}")
