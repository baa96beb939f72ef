"""A native batched TorchRL environment: E swarms as one ``EnvBase`` with ``batch_size=[E]``.

    from mjswarm.torchrl import make_torchrl_env
    env = make_torchrl_env(task="thesis_rich", num_envs=64)       # EnvConfig fields as keyword arguments
    td = env.rollout(100)                                         # ("rover", "observation") [64, 100, 7, 108]

One agent group, ``"rover"`` (TorchRL's multi-agent convention, as VMAS and BenchMARL use it): per rover
``("rover", "observation")`` [E, N, 3B + F] (LIDAR, then ``env.features``), ``("rover", "action")`` [E, N, 2]
bounded by ``max_action``, ``("rover", "reward")`` [E, N, 1] and ``("rover", "done" / "terminated" /
"truncated")`` [E, N, 1]; the swarm's ``done`` / ``terminated`` / ``truncated`` [E, 1] at the root (all rovers of
a swarm end together) and, where the environment computes it, the critic's occupancy grid as ``"state"``
[E, C, H, W]. A finished swarm stays done until it is reset: ``_reset`` with a ``"_reset"`` mask (at the root or
in the group) starts new episodes in the masked swarms only, each from its own layout stream
(``SwarmEnv.reset_envs``; all of them when the mask holds all), as the collectors' ``step_and_maybe_reset``
asks. ``set_seed(s)``: the next full reset (one without a mask) is ``SwarmEnv.reset(s)``, so a seed gives the same
rollouts as the raw environment. A deployed policy acts here through ``mjswarm.torchrl_policy.PolicyModule``.

The swarms step in this process (``env.workers`` must be 1); tensors are moved to ``device``.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import torch
from tensordict import TensorDict, TensorDictBase
from torchrl.data import Bounded, Categorical, Composite, Unbounded
from torchrl.envs import EnvBase

from mjswarm.envs import make_env
from mjswarm.envs.config import EnvConfig
from mjswarm.gym_env import policy_input_box
from mjswarm.typedconfig import from_dict, merge, to_dict, validate_tree

__all__ = ["GROUP", "SwarmTorchRLEnv", "make_torchrl_env"]

GROUP = "rover"
"""The agent group's key."""


def _flag(shape: tuple[int, ...], device: torch.device) -> Categorical:
    return Categorical(2, shape=torch.Size(shape), dtype=torch.bool, device=device)


class SwarmTorchRLEnv(EnvBase):
    """``cfg.num_envs`` swarms behind TorchRL's ``EnvBase`` (see the module docstring)."""

    def __init__(self, cfg: EnvConfig, device: str | torch.device = "cpu") -> None:
        if cfg.workers != 1:
            raise ValueError(f"env.workers must be 1 for the TorchRL environment, got {cfg.workers}")
        validate_tree(cfg)
        e, n = cfg.num_envs, cfg.num_agents
        super().__init__(device=device, batch_size=torch.Size([e]))
        self.cfg = cfg
        self.swarm = make_env(cfg, autoreset=False)
        self._next_seed: int | None = None
        self._rng = np.random.default_rng()
        box = policy_input_box(cfg, n)
        dev = self.device
        observation = {GROUP: Composite(
            observation=Bounded(torch.as_tensor(box.low).expand(e, n, -1).clone(),
                                torch.as_tensor(box.high).expand(e, n, -1).clone(), shape=(e, n, box.shape[-1]),
                                dtype=torch.float32, device=dev),
            shape=(e, n), device=dev)}
        grid = self.swarm.grid_shape  # None: this environment computes no critic grid
        if grid is not None:
            observation["state"] = Bounded(0.0, 1.0, shape=(e, *grid), dtype=torch.float32,
                                           device=dev)
        self.observation_spec = Composite(observation, shape=(e,), device=dev)
        self.action_spec = Composite({GROUP: Composite(
            action=Bounded(-cfg.max_action, cfg.max_action, shape=(e, n, 2), dtype=torch.float32, device=dev),
            shape=(e, n), device=dev)}, shape=(e,), device=dev)
        self.reward_spec = Composite({GROUP: Composite(
            reward=Unbounded(shape=(e, n, 1), dtype=torch.float32, device=dev), shape=(e, n), device=dev)},
            shape=(e,), device=dev)
        flags = {k: _flag((e, 1), dev) for k in ("done", "terminated", "truncated")}
        group = Composite({k: _flag((e, n, 1), dev) for k in flags}, shape=(e, n), device=dev)
        self.done_spec = Composite({**flags, GROUP: group}, shape=(e,), device=dev)
        self._done = np.zeros(e, dtype=bool)

    # ------------------------------------------------------------------ EnvBase
    def _set_seed(self, seed: int | None) -> None:
        self._next_seed = seed
        self._rng = np.random.default_rng(seed)

    def _reset(self, tensordict: TensorDictBase | None = None, **kwargs: Any) -> TensorDictBase:
        mask = self._reset_mask(tensordict)
        if mask is None:  # a masked reset, all swarms included, continues each swarm's own layout stream
            seed = self._next_seed if self._next_seed is not None else int(self._rng.integers(2**31))
            self._next_seed = None
            obs = self.swarm.reset(seed)
            self._done[:] = False
        else:
            obs = self.swarm.reset_envs(np.flatnonzero(mask))
            self._done[mask] = False
        false = np.zeros(self.cfg.num_envs, dtype=bool)
        return self._output(obs, self._done.copy(), false, false)

    def _step(self, tensordict: TensorDictBase) -> TensorDictBase:
        action = tensordict.get((GROUP, "action")).detach().to("cpu", torch.float64).numpy()
        result = self.swarm.step(action)
        terminated, truncated = result.terminated.astype(bool), result.truncated.astype(bool)
        self._done = terminated | truncated
        out = self._output(result.obs, self._done, terminated, truncated)
        out.set((GROUP, "reward"), self._tensor(result.rewards[..., None], torch.float32))
        return out

    # ------------------------------------------------------------------ helpers
    def _reset_mask(self, tensordict: TensorDictBase | None) -> np.ndarray | None:
        if tensordict is None:
            return None
        for key in ("_reset", (GROUP, "_reset")):
            mask = tensordict.get(key, None)
            if mask is not None:
                mask = mask.detach().cpu().numpy().reshape(self.cfg.num_envs, -1)
                return mask.any(axis=1)
        return None

    def _tensor(self, array: np.ndarray, dtype: torch.dtype) -> torch.Tensor:
        """A tensor of its own (never a view of the swarm's buffers, which later steps and resets rewrite)."""
        return torch.tensor(array, dtype=dtype, device=self.device)

    def _output(self, obs: Any, done: np.ndarray, terminated: np.ndarray, truncated: np.ndarray) -> TensorDict:
        e, n = self.cfg.num_envs, self.cfg.num_agents
        group: dict[str, torch.Tensor] = {"observation": self._tensor(obs.policy_input(), torch.float32)}
        out: dict[str, Any] = {}
        for name, flag in (("done", done), ("terminated", terminated), ("truncated", truncated)):
            root = self._tensor(flag[:, None], torch.bool)
            out[name] = root
            group[name] = root[:, None, :].expand(e, n, 1).clone()
        out[GROUP] = TensorDict(group, batch_size=(e, n), device=self.device)
        if obs.grid is not None and "state" in self.observation_spec.keys():
            out["state"] = self._tensor(obs.grid, torch.float32)
        return TensorDict(out, batch_size=(e,), device=self.device)

    def close(self, *, raise_if_closed: bool = True) -> None:  # noqa: D102
        self.swarm.close()
        super().close(raise_if_closed=raise_if_closed)


def make_torchrl_env(task: str | None = None, num_envs: int = 64, device: str | torch.device = "cpu",
                     **fields: Any) -> SwarmTorchRLEnv:
    """``num_envs`` swarms of a named task (``mjswarm-tasks``; default: the environment defaults) as one batched
    TorchRL environment; keyword arguments are ``EnvConfig`` fields over the task's (sections as dicts)."""
    base: dict[str, Any] = {}
    if task is not None:
        from mjswarm.tasks import get_task

        base = to_dict(get_task(task).env_config())
    cfg = from_dict(EnvConfig, merge(base, {**fields, "num_envs": num_envs, "workers": 1, "ray": None}), "env")
    return SwarmTorchRLEnv(cfg, device)
