"""The whole configuration of a run: ``env``, ``algo`` and ``train`` sections.

``load_config(path, overrides)`` reads YAML (``base:`` files merged underneath; a packaged preset
name such as ``quick`` or ``mujoco/slide`` where no such file exists), applies dotted ``--set``
overrides, builds the typed sections and validates them before any work.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import yaml

from mjswarm.envs.config import EnvConfig
from mjswarm.learn.config import AlgoConfig, TrainConfig
from mjswarm.resources import resolve_config
from mjswarm.typedconfig import ConfigError, from_dict, load_yaml, merge, parse_overrides, to_dict, validate_tree

__all__ = ["Config", "ConfigError", "load_config", "config_from_dict", "save_config"]


@dataclass
class Config:
    """A run: the environment, the learner and the training budget."""

    env: EnvConfig = field(default_factory=EnvConfig)
    """The swarm environment."""
    algo: AlgoConfig = field(default_factory=AlgoConfig)
    """The learner."""
    train: TrainConfig = field(default_factory=TrainConfig)
    """Budget, seed, device and outputs."""

    def validate(self) -> None:
        """Checks that span sections (each section validates itself first)."""
        check = getattr(self.algo, "check_env", None)
        if callable(check):
            check(self.env)


def config_from_dict(data: dict[str, Any], overrides: list[str] | None = None) -> Config:
    """Typed, validated config from plain data plus ``key.path=value`` overrides."""
    data = merge(data, parse_overrides(overrides))
    cfg = from_dict(Config, data)
    validate_tree(cfg)
    return cfg


def load_config(path: str | Path | None, overrides: list[str] | None = None) -> Config:
    """Read a YAML config - a file, or a packaged preset by name - (the defaults when ``path`` is None) and
    validate it."""
    data = load_yaml(resolve_config(path)) if path is not None else {}
    return config_from_dict(data, overrides)


def save_config(cfg: Config, path: str | Path) -> None:
    Path(path).write_text(yaml.safe_dump(to_dict(cfg), sort_keys=False))
