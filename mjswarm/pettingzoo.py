"""PettingZoo view of one swarm: a ``ParallelEnv`` with one agent per rover.

    from mjswarm.pettingzoo import parallel_env
    env = parallel_env(num_agents=7, backend="mujoco")   # EnvConfig fields, dotted sections as dicts
    env = parallel_env(task="thesis_rich")               # a named task's environment (mjswarm-tasks)
    obs, infos = env.reset(seed=0)                       # {"rover_0": policy input (3B + F,), ...}
    obs, rewards, terms, truncs, infos = env.step({a: env.action_space(a).sample() for a in env.agents})

The batched ``SwarmEnv`` (one environment, no auto-reset) is the source of truth, as for the
Gymnasium view. Each rover observes its own policy input (LIDAR, then ``env.features``) and gets its
own reward (``env.reward_type``); all rovers end together, so ``agents`` empties when the episode does.
Rewards are per rover; ``infos`` carry each rover's position, targets found and collision flag (after reset
too: none found, no collision), so TorchRL's ``PettingZooWrapper`` takes it as it is.

A deployed mjswarm policy drives the view through ``PolicyAgents``, which carries a recurrent policy's memory
from step to step and restarts it with each episode:

    agents = PolicyAgents(load_policy("results/baselines/policies/thesis_rich_ippo_s0.pt"))
    obs, _ = env.reset(seed=0)
    agents.reset()
    while env.agents:
        obs, rewards, terms, truncs, infos = env.step(agents.act(obs))
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import gymnasium as gym
import numpy as np
from pettingzoo import ParallelEnv

from mjswarm.envs.config import EnvConfig
from mjswarm.gym_env import one_swarm, policy_input_box

if TYPE_CHECKING:
    from mjswarm.learn.policy import Policy

__all__ = ["ExplorationParallelEnv", "PolicyAgents", "parallel_env"]


class ExplorationParallelEnv(ParallelEnv):
    """One swarm-exploration episode at a time, rovers ``rover_0`` .. ``rover_{N-1}`` acting together."""

    metadata = {"render_modes": [], "name": "mjswarm_exploration_v0", "is_parallelizable": True}

    def __init__(self, config: EnvConfig | dict[str, Any] | None = None, task: str | None = None,
                 **fields: Any) -> None:
        config, self.swarm = one_swarm(config, fields, task)
        self.cfg = config
        self.possible_agents = [f"rover_{i}" for i in range(config.num_agents)]
        self.agents: list[str] = []
        obs_space = policy_input_box(config)
        act_space = gym.spaces.Box(-config.max_action, config.max_action, shape=(2,), dtype=np.float32)
        # One space object per agent, returned every time (the API test checks identity).
        self._obs_spaces = {a: obs_space for a in self.possible_agents}
        self._act_spaces = {a: act_space for a in self.possible_agents}
        self._rng = np.random.default_rng()

    def observation_space(self, agent: str) -> gym.spaces.Box:
        return self._obs_spaces[agent]

    def action_space(self, agent: str) -> gym.spaces.Box:
        return self._act_spaces[agent]

    def reset(self, seed: int | None = None, options: dict | None = None) -> tuple[dict, dict]:
        """Start an episode; the same seed gives the same episode (None: one drawn from this env's RNG)."""
        if seed is not None:
            self._rng = np.random.default_rng(seed)
        obs = self.swarm.reset(int(self._rng.integers(2**31)) if seed is None else seed)
        self.agents = list(self.possible_agents)
        return self._split(obs.policy_input()[0]), self._infos(obs.positions[0])

    def step(self, actions: dict[str, np.ndarray]) -> tuple[dict, dict, dict, dict, dict]:
        """Advance every rover; a rover missing from ``actions`` stays where it is."""
        if not self.agents:
            raise RuntimeError("the episode is over: call reset()")
        joint = np.zeros((1, len(self.possible_agents), 2))
        for i, agent in enumerate(self.possible_agents):
            if agent in actions:
                joint[0, i] = np.asarray(actions[agent], dtype=np.float64).reshape(2)
        result = self.swarm.step(joint)
        obs = self._split(result.obs.policy_input()[0])
        rewards = {a: float(result.rewards[0, i]) for i, a in enumerate(self.possible_agents)}
        terminated = {a: bool(result.terminated[0]) for a in self.possible_agents}
        truncated = {a: bool(result.truncated[0]) for a in self.possible_agents}
        infos = self._infos(result.obs.positions[0], result.info["found"][0], result.info["collided"][0])
        if result.done[0]:
            self.agents = []
        return obs, rewards, terminated, truncated, infos

    def _split(self, inputs: np.ndarray) -> dict[str, np.ndarray]:
        return {a: inputs[i].astype(np.float32, copy=True) for i, a in enumerate(self.possible_agents)}

    def _infos(self, positions: np.ndarray, found: np.ndarray | None = None,
               collided: np.ndarray | None = None) -> dict[str, dict]:
        # The same keys after reset as after a step (nothing found, no collision yet): wrappers that build their
        # specs from the first infos (TorchRL's PettingZooWrapper) then find every key they fill later.
        n = len(self.possible_agents)
        found = np.zeros(n, dtype=np.int64) if found is None else found
        collided = np.zeros(n, dtype=bool) if collided is None else collided
        return {agent: {"position": positions[i].copy(), "found": int(found[i]), "collided": bool(collided[i])}
                for i, agent in enumerate(self.possible_agents)}

    def render(self) -> None:
        """No on-line rendering: record episodes with ``mjswarm-render`` instead."""
        return None

    def close(self) -> None:
        self.swarm.close()


def parallel_env(task: str | None = None, **overrides: Any) -> ExplorationParallelEnv:
    """The PettingZoo parallel env over one swarm: a named task's environment (``mjswarm-tasks``; default:
    the environment defaults), with keyword arguments as ``EnvConfig`` fields over it (sections as dicts,
    e.g. ``layout={"mode": "rich"}``, ``mujoco={"rover": "diffdrive"}``)."""
    return ExplorationParallelEnv(None, task, **overrides)


class PolicyAgents:
    """A deployed ``Policy`` acting for every rover of one PettingZoo swarm: ``reset()`` where an episode starts,
    then ``act(observations)`` once per step; the actions are ``Policy.act``'s on the raw environment."""

    def __init__(self, policy: Policy, deterministic: bool = True) -> None:
        self.policy = policy
        self.deterministic = deterministic
        self._elapsed = np.zeros(1, dtype=np.int64)

    def reset(self) -> None:
        """The next ``act`` starts an episode: a recurrent policy's memory restarts."""
        self._elapsed[:] = 0

    def act(self, observations: dict[str, np.ndarray]) -> dict[str, np.ndarray]:
        """Every agent's action from every agent's observation (``rover_0`` .. in order)."""
        agents = sorted(observations, key=lambda a: int(a.rsplit("_", 1)[1]))
        inputs = np.stack([observations[a] for a in agents])[None]
        actions = self.policy.act_on(inputs, self._elapsed, self.deterministic)[0]
        self._elapsed += 1
        return {a: actions[i].astype(np.float32) for i, a in enumerate(agents)}
