"""The thesis's exploration task: collect the targets scattered over the map.

A target is collected when a rover ends a step closer than ``env.target_radius`` to it and is
credited to the nearest such rover (lowest index on ties); the swarm's count counts it once.
Rewards follow Eq. 7 (``env.reward_type``: local, mixed or global, collisions always individual).
The episode terminates when every reachable target is gone. Targets are the markers of the
MuJoCo scene and what the LIDAR's target channel sees.

Its settings are the env's own fields (``target_radius``, ``reward_type``, ``collision_weight``,
``mixed_weight``, ``layout.num_targets``), where every config and committed policy has them.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING, ClassVar

import numpy as np

from mjswarm.arrays import namespace
from mjswarm.scenarios.base import EnvSettings, Metrics, Scenario, SceneMarkers, StepProgress, SwarmView

if TYPE_CHECKING:
    from mjswarm.layout import Layout


@dataclass
class ExplorationConfig:
    """The exploration task has no settings of its own (see the module docstring)."""

    def validate(self) -> None:
        pass


def collect_targets(
    positions: np.ndarray, targets: np.ndarray, alive: np.ndarray, radius: float
) -> tuple[np.ndarray, np.ndarray]:
    """Targets collected this step and who gets the credit.

    positions [E, N, 2], targets [E, T, 2], alive [E, T]. A target is collected when a rover
    ends the step closer than ``radius``; it goes to the nearest such rover (lowest index on
    ties). Returns (found [E, N] int64, collected [E, T] bool). NumPy arrays or any array API
    library's (``mjswarm.arrays``).
    """
    xp = namespace(positions, targets, alive)
    e, n, _ = positions.shape
    if targets.shape[1] == 0:
        return xp.zeros((e, n), dtype=xp.int64), xp.zeros_like(alive)
    dx = positions[:, :, None, 0] - targets[:, None, :, 0]
    dy = positions[:, :, None, 1] - targets[:, None, :, 1]
    d2 = dx * dx + dy * dy  # [E, N, T]
    within = (d2 < radius * radius) & alive[:, None, :]
    collected = xp.any(within, axis=1)
    winner = xp.argmin(xp.where(within, d2, xp.inf), axis=1)  # first minimum = lowest index
    if xp is np:  # the few collected targets credited sparsely
        found = np.zeros((e, n), dtype=np.int64)
        ei, ti = np.nonzero(collected)
        np.add.at(found, (ei, winner[ei, ti]), 1)
        return found, collected
    rovers = xp.arange(n, device=positions.device)  # on a device: every (rover, target) at once, no waiting
    credited = (winner[:, None, :] == rovers[None, :, None]) & collected[:, None, :]  # [E, N, T]
    return xp.sum(credited, axis=2, dtype=xp.int64), collected


class ExplorationScenario(Scenario):
    """Collect targets: the thesis task."""

    name = "exploration"
    Config = ExplorationConfig
    metrics: ClassVar[dict[str, str]] = {
        "targets_explored": "targets explored",
        "reachable_targets": "reachable targets",
        "total_targets": "targets",
    }
    primary = "targets_explored"
    short = "targets"
    found_label = "targets found"
    context_metrics = ("reachable_targets",)

    @classmethod
    def headline(cls, record: dict[str, float]) -> str:
        return f"{int(record['targets_explored'])}/{int(record['total_targets'])} targets explored"

    def initialize_episodes(self, env: SwarmView, env_ids: np.ndarray, metrics: Metrics) -> None:
        xp = namespace(self.targets_valid)
        metrics["reachable_targets"][env_ids] = xp.sum(self.targets_reachable[env_ids], axis=1, dtype=xp.float64)
        metrics["total_targets"][env_ids] = xp.sum(self.targets_valid[env_ids], axis=1, dtype=xp.float64)

    def after_step(self, env: SwarmView, unstable: np.ndarray, metrics: Metrics) -> StepProgress:
        xp = namespace(self.targets_valid)
        found, collected = collect_targets(env.positions, self.targets, self.targets_alive, env.cfg.target_radius)
        found[unstable] = 0
        collected[unstable] = False
        self.targets_alive &= ~collected
        metrics["targets_explored"] += xp.sum(found, axis=1, dtype=xp.float64)
        return StepProgress(found=found, gain=found, collected=collected)

    def terminated(self, env: SwarmView) -> np.ndarray:
        xp = namespace(self.targets_alive)
        return ~xp.any(self.targets_alive & self.targets_reachable, axis=1)

    @classmethod
    def scene_markers(cls, layout: Layout, env_cfg: EnvSettings) -> SceneMarkers:
        return SceneMarkers(layout.targets, env_cfg.target_radius)
