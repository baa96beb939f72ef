"""Policies usable everywhere a policy is (``evaluate``, the tools, the Gymnasium / PettingZoo views):
anything with ``act(obs, deterministic) -> actions [E, N, 2]``.

Scripted references, by name (``mjswarm-eval random``, ``--policy heuristic``, ...):

- ``random``: uniform random guidance (``simple.RandomPolicy``, the one random policy);
- ``zero``: every rover stays put;
- ``heuristic``: LIDAR only - nearest seen target, else spread-out exploration, avoiding rocks;
- ``planner``: PRIVILEGED - knows every target and rock and plans each rover's visits under the
  motion rules; an upper reference, bound to the environment it acts in (``bind_env``).

A trained policy is a checkpoint or run directory (``mjswarm.learn.policy.load_policy``).
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from mjswarm.envs.config import EnvConfig
from mjswarm.policies.heuristic import HeuristicPolicy
from mjswarm.policies.planner import PlannerPolicy
from mjswarm.policies.simple import RandomPolicy, ZeroPolicy

SCRIPTED = ("random", "zero", "heuristic", "planner")
"""The names ``make_scripted`` and the tools accept (a run directory of one of these names: pass ./NAME)."""

__all__ = ["SCRIPTED", "HeuristicPolicy", "PlannerPolicy", "RandomPolicy", "ZeroPolicy", "bind_env",
           "load_named_policy", "make_scripted"]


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


def load_named_policy(name: str | Path, env_cfg: EnvConfig | None = None, seed: int = 0) -> tuple[Any, Any]:
    """(policy, its Config or None): a scripted name (for ``env_cfg``, default: the defaults), or a
    checkpoint / run directory with its config.

    Raises FileNotFoundError for a path that does not exist, and the learner's CheckpointError for a
    file that is not a usable checkpoint.
    """
    if str(name) in SCRIPTED:
        return make_scripted(str(name), env_cfg if env_cfg is not None else EnvConfig(), seed), None
    path = Path(name)
    if not path.exists():
        raise FileNotFoundError(
            f"checkpoint {str(path)!r} does not exist: pass a run directory (RUN/checkpoints/*.pt), "
            f"a .pt file, or one of {'|'.join(SCRIPTED)}"
        )
    from mjswarm.learn.policy import load_policy  # torch: only when a checkpoint is asked for

    policy = load_policy(path)
    return policy, policy.config
