"""A deployed mjswarm policy as a TorchRL module, its memory carried in the tensordict.

    from mjswarm.torchrl import make_torchrl_env
    from mjswarm.torchrl_policy import PolicyModule
    module = PolicyModule.load("results/baselines/policies/thesis_rich_ippo_s0.pt")
    env = module.make_env(task="thesis_rich", num_envs=8)          # the task as the policy sees it, wrapped
    td = env.rollout(300, module)                                  # ("rover", "action") [8, 300, 7, 2]

A policy reads the inputs it was trained with (its ``env.features``): ``make_env`` builds the task's environment
with them (``make_torchrl_env(..., features=...)``), and ``wrap`` refuses an environment whose observation has
another width.

A feed-forward actor maps ``("rover", "observation")`` to ``("rover", "action")``. A recurrent one (``algo.
actor_memory: gru``) also reads ``("rover", "memory")`` [E, N, H] and writes the next memory to ``("next",
"rover", "memory")``, TorchRL's convention for recurrent modules (``GRUModule``): ``step_mdp`` carries it to the
next step. ``wrap`` appends what that needs: ``InitTracker`` (``"is_init"``: the memory restarts where a swarm's
episode does, as ``Policy.act`` restarts it where ``Observation.elapsed`` is 0) and a ``TensorDictPrimer`` that
puts zero memory into every reset's output. The actions are the ones ``Policy.act`` gives on the raw environment
(tests/test_torchrl_policy.py).
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import torch
from tensordict import TensorDictBase
from tensordict.nn import TensorDictModuleBase
from torchrl.data import Composite, Unbounded
from torchrl.envs import EnvBase, InitTracker, TensorDictPrimer, TransformedEnv

from mjswarm.learn.policy import Policy, load_policy
from mjswarm.torchrl import GROUP, make_torchrl_env
from mjswarm.typedconfig import to_dict

__all__ = ["MEMORY", "PolicyModule"]

MEMORY = (GROUP, "memory")
"""Where a recurrent policy's memory lives in the tensordict, [E, N, H]."""


class PolicyModule(TensorDictModuleBase):
    """The shared actor of ``policy`` over the ``"rover"`` group: the Gaussian mean (``deterministic``) or a
    sample of it (torch's global generator)."""

    def __init__(self, policy: Policy, deterministic: bool = True) -> None:
        super().__init__()
        self.trained_env = getattr(policy.config, "env", None)
        """The environment config the policy was trained in (its inputs); None for a policy without a config."""
        self.actor = policy.actor
        self.recurrent = policy.recurrent
        self.deterministic = deterministic
        self.in_keys = [(GROUP, "observation"), *(["is_init", MEMORY] if self.recurrent else [])]
        self.out_keys = [(GROUP, "action"), *([("next", *MEMORY)] if self.recurrent else [])]

    @classmethod
    def load(cls, path: str | Path, deterministic: bool = True, device: str | torch.device = "cpu") -> PolicyModule:
        """The module of a policy file, checkpoint or run directory (``load_policy``)."""
        return cls(load_policy(path, device), deterministic)

    @torch.no_grad()
    def forward(self, tensordict: TensorDictBase) -> TensorDictBase:
        own = tensordict.get((GROUP, "observation"))
        if self.recurrent:
            memory = tensordict.get(MEMORY, None)
            starts = tensordict.get("is_init", None)
            if memory is None or starts is None:
                raise KeyError(f"a recurrent policy reads {MEMORY} and 'is_init': run it in PolicyModule.wrap(env)")
            memory = memory * (~starts)[..., None].to(memory.dtype)  # [E, 1, 1]: a new episode starts afresh
            dist, memory = self.actor.step(own, memory)
            tensordict.set(("next", *MEMORY), memory)
        else:
            dist = self.actor.dist(own)
        tensordict.set((GROUP, "action"), dist.mean if self.deterministic else dist.sample())
        return tensordict

    def make_env(self, task: str | None = None, num_envs: int = 64, device: str | torch.device = "cpu",
                 **fields: Any) -> TransformedEnv:
        """``make_torchrl_env(task, num_envs, device, **fields)`` with this policy's ``env.features`` (the inputs it
        was trained with), wrapped (``wrap``)."""
        if self.trained_env is not None and "features" not in fields:
            fields["features"] = to_dict(self.trained_env.features)
        return self.wrap(make_torchrl_env(task, num_envs, device, **fields))

    def wrap(self, env: EnvBase) -> TransformedEnv:
        """``env`` (a ``make_torchrl_env`` environment) with what this module needs: for a recurrent policy an
        ``InitTracker`` and the primer of its memory; a feed-forward policy needs nothing (``env`` comes back
        as a ``TransformedEnv`` all the same). Raises ValueError when the env's observation is not as wide as
        the policy's input."""
        width = env.observation_spec[GROUP, "observation"].shape[-1]
        if self.trained_env is not None:
            wanted = self.trained_env.policy_dim
            if width != wanted:
                raise ValueError(
                    f"the environment gives {width} inputs per rover, the policy reads {wanted} (its LIDAR and "
                    f"env.features); build the environment with its features: module.make_env(task=...) or "
                    f"make_torchrl_env(..., features=...)")
        wrapped = env if isinstance(env, TransformedEnv) else TransformedEnv(env)
        if not self.recurrent:
            return wrapped
        e = tuple(env.batch_size)
        n = env.observation_spec[GROUP, "observation"].shape[len(e)]
        memory = Unbounded(shape=(*e, n, self.actor.memory_size), dtype=torch.float32, device=env.device)
        wrapped.append_transform(InitTracker())
        wrapped.append_transform(TensorDictPrimer(
            Composite({GROUP: Composite(memory=memory, shape=(*e, n), device=env.device)}, shape=e,
                      device=env.device), reset_key="_reset"))
        return wrapped
