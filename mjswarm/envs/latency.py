"""Action latency: the batched environment applies each guidance action ``k`` steps late.

Backend-agnostic: it wraps any :class:`~mjswarm.envs.core.SwarmEnv`; ``make_env`` puts it
around the backend when ``env.action_latency > 0``, for training and evaluation alike. At the start of every
episode the queue holds ``k`` zero actions (the rovers wait), so the policy's first action
lands at step ``k``. Auto-reset environments get a fresh queue where an episode ended.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from mjswarm.envs.core import Observation, StepResult, SwarmEnv


class ActionLatency:
    """A SwarmEnv view whose ``step(actions)`` applies the actions given ``steps`` calls earlier."""

    def __init__(self, env: SwarmEnv, steps: int) -> None:
        if steps < 0:
            raise ValueError(f"action latency must be >= 0 steps, got {steps}")
        self.env = env
        self.steps = steps
        self.queue = np.zeros((steps, env.num_envs, env.num_agents, 2))

    def __getattr__(self, name: str) -> Any:
        return getattr(self.env, name)

    def reset(self, seed: int | None = None) -> Observation:
        self.queue[:] = 0.0
        return self.env.reset(seed)

    def state_dict(self) -> dict:
        """The wrapped environment's state plus the actions still in flight."""
        import torch

        return {**self.env.state_dict(), "latency_queue": torch.from_numpy(self.queue.copy())}

    def load_state_dict(self, state: dict) -> None:
        queue = state.get("latency_queue")
        if queue is None or tuple(queue.shape) != self.queue.shape:
            raise ValueError(f"saved environment state holds no action queue of shape {self.queue.shape}")
        self.env.load_state_dict(state)
        self.queue = queue.numpy().copy()

    def step(self, actions: np.ndarray) -> StepResult:
        if self.steps == 0:
            return self.env.step(actions)
        actions = np.asarray(actions, dtype=np.float64)
        applied = self.queue[0].copy()
        self.queue[:-1] = self.queue[1:]
        self.queue[-1] = actions
        result = self.env.step(applied)
        if self.env.autoreset:
            self.queue[:, result.done] = 0.0
        return result
