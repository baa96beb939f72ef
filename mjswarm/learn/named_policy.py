"""Any policy by name, as the tools take one: a scripted reference (``mjswarm.policies``) or a trained
checkpoint / run directory (``mjswarm.learn.policy.load_policy``; torch is imported only then)."""

from __future__ import annotations

from pathlib import Path
from typing import Any

from mjswarm.envs.config import EnvConfig
from mjswarm.policies import SCRIPTED, make_scripted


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
