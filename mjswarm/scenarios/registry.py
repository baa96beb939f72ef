"""The scenarios by name, and their config sections (``env.scenario``, ``env.scenarios.<name>``).

Adding a scenario: one file with its ``Scenario`` subclass and config dataclass, then its entry
here: a line in ``SCENARIOS`` and a field of ``ScenarioSections`` (tests/test_scenarios.py checks that
the two agree and runs every registered scenario on every backend).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

from mjswarm.scenarios.base import EnvSettings, Scenario
from mjswarm.scenarios.coverage import CoverageConfig, CoverageScenario
from mjswarm.scenarios.exploration import ExplorationConfig, ExplorationScenario

SCENARIOS: dict[str, type[Scenario]] = {
    "exploration": ExplorationScenario,
    "coverage": CoverageScenario,
}
"""Registered scenarios; the first is the default."""


@dataclass
class ScenarioSections:
    """Every scenario's settings, by name; only ``env.scenario``'s section is read."""

    exploration: ExplorationConfig = field(default_factory=ExplorationConfig)
    """The thesis task: collect targets (its settings are the env's target and reward fields)."""
    coverage: CoverageConfig = field(default_factory=CoverageConfig)
    """Planetary mapping: sweep the free ground with each rover's sensor footprint."""


def scenario_type(name: str) -> type[Scenario]:
    """The scenario class registered as ``name`` (ValueError naming the allowed values)."""
    try:
        return SCENARIOS[name]
    except KeyError:
        raise ValueError(f"env.scenario: {name!r} is not one of {list(SCENARIOS)}") from None


def make_scenario(env_cfg: EnvSettings, num_envs: int, max_targets: int, device: Any = None) -> Scenario:
    """The scenario of ``env_cfg`` for ``num_envs`` environments of at most ``max_targets`` targets, its state in
    NumPy arrays (``device`` None) or torch tensors on ``device``."""
    return scenario_type(env_cfg.scenario)(env_cfg, num_envs, max_targets, device)
