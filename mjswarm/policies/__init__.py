"""Policies usable everywhere a policy is (``evaluate``, the tools, the Gymnasium / PettingZoo views):
anything with ``act(obs, deterministic) -> actions [E, N, 2]``.

Scripted references, by name (``mjswarm-eval random``, ``--policy heuristic``, ...):

- ``random``: uniform random guidance (``simple.RandomPolicy``, the one random policy);
- ``zero``: every rover stays put;
- ``heuristic``: LIDAR only - nearest seen target, else spread-out exploration, avoiding rocks;
- ``planner``: PRIVILEGED - knows every target and rock and plans each rover's visits under the
  motion rules; an upper reference, bound to the environment it acts in (``bind_env``).

A trained policy is a checkpoint or run directory (``mjswarm.learn.policy.load_policy``); the tools take
either kind by name through ``mjswarm.learn.named_policy.load_named_policy``.
"""

from __future__ import annotations

from typing import Any

from mjswarm.envs.config import EnvConfig
from mjswarm.policies.heuristic import HeuristicPolicy
from mjswarm.policies.planner import PlannerPolicy
from mjswarm.policies.simple import RandomPolicy, ZeroPolicy

SCRIPTED = ("random", "zero", "heuristic", "planner")
"""The names ``make_scripted`` and the tools accept (a run directory of one of these names: pass ./NAME)."""

__all__ = ["SCRIPTED", "HeuristicPolicy", "PlannerPolicy", "RandomPolicy", "ZeroPolicy", "bind_env", "make_scripted"]


def make_scripted(name: str, env_cfg: EnvConfig, seed: int = 0) -> Any:
    """The scripted policy ``name`` for environments configured by ``env_cfg`` (seeded where random)."""
    if name == "random":
        return RandomPolicy(env_cfg.max_action, seed)
    if name == "zero":
        return ZeroPolicy()
    if name == "heuristic":
        return HeuristicPolicy(env_cfg, seed)
    if name == "planner":
        return PlannerPolicy(env_cfg)
    raise ValueError(f"unknown scripted policy {name!r}; known: {list(SCRIPTED)}")


def bind_env(policy: Any, env: Any) -> None:
    """Give a privileged policy (one with ``bind``) the environment it is about to act in; others ignore it."""
    bind = getattr(policy, "bind", None)
    if callable(bind):
        bind(env)
