"""A deployable policy: the shared actor alone, loaded from a checkpoint.

policy = load_policy("runs/x")          # run dir or .pt file
actions = policy.act(obs, deterministic=True)   # [E, N, 2] for any E and N
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import torch

from mjswarm.config import Config, config_from_dict
from mjswarm.envs.core import Observation
from mjswarm.learn.checkpoint import (
    FORMAT,
    POLICY_FORMAT,
    CheckpointError,
    checkpoint_config,
    load_checkpoint,
    resolve_checkpoint,
)
from mjswarm.learn.learners import learner_type


class Policy:
    """The shared per-rover actor (any learner's: a module with ``dist(policy_input)``); works with any number of
    rovers and environments."""

    def __init__(
        self, actor: torch.nn.Module, config: Config | None = None, device: str | torch.device = "cpu", seed: int = 0
    ) -> None:
        self.actor = actor.to(device).eval()
        self.config = config
        self.device = torch.device(device)
        self.gen = torch.Generator().manual_seed(seed)
        self.memory: torch.Tensor | None = None
        """A recurrent actor's memory after the last call, [E, N, H]; it restarts where ``obs.elapsed`` is 0."""

    @torch.no_grad()
    def act(self, obs: Observation, deterministic: bool = True) -> np.ndarray:
        """Actions [E, N, 2]: the Gaussian mean (deployment) or a sample from it. A recurrent actor carries its
        memory from call to call (one call per step of the same batch), starting afresh with each episode."""
        return self.act_on(obs.policy_input(), obs.elapsed, deterministic)

    @torch.no_grad()
    def act_on(self, inputs: np.ndarray, elapsed: np.ndarray | None, deterministic: bool = True) -> np.ndarray:
        """``act`` over the arrays an observation holds: the policy inputs [E, N, D] and the steps each
        environment is into its episode [E] (0: it starts; only a recurrent actor reads it)."""
        own = torch.as_tensor(inputs, device=self.device)
        if self.recurrent:
            dist, self.memory = self.actor.step(own, self.actor.carried(self.memory, elapsed, own.shape[1]))
        else:
            dist = self.actor.dist(own)
        if deterministic:
            return dist.mean.cpu().numpy()
        noise = torch.randn(dist.mean.shape, generator=self.gen).to(self.device)
        return (dist.mean + dist.stddev * noise).cpu().numpy()

    @property
    def recurrent(self) -> bool:
        """The actor has memory (``RecurrentActor``: ``carried``, ``step``, ``initial_state``)."""
        return hasattr(self.actor, "carried")


def load_policy(path: str | Path, device: str | torch.device = "cpu") -> Policy:
    """Policy from a policy file, a checkpoint file or a run directory (final.pt, else best.pt, else last.pt)."""
    data = load_checkpoint(resolve_checkpoint(path), map_location=device, formats=(FORMAT, POLICY_FORMAT))
    cfg = config_from_dict(checkpoint_config(data))
    actor = learner_type(cfg.algo.name).build_actor(cfg.algo, cfg.env)
    try:
        actor.load_state_dict(data["actor"] if data["format"] == POLICY_FORMAT else data["learner"]["actor"])
    except (RuntimeError, KeyError) as exc:
        raise CheckpointError(f"checkpoint {str(path)!r}: actor weights do not match its config: {exc}") from exc
    return Policy(actor, cfg, device)
