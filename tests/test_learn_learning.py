"""The default learner explores clearly more targets than random actions on a small problem."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import torch

from mjswarm.config import load_config
from mjswarm.envs import make_env
from mjswarm.learn.evaluate import evaluate
from mjswarm.learn.policy import Policy
from mjswarm.learn.ppo import PPO
from mjswarm.policies import RandomPolicy

ROOT = Path(__file__).resolve().parents[1]
SMALL = [
    "env.num_envs=8", "env.num_agents=3", "env.max_steps=30", "env.layout.map_size=[40,40]", "env.grid_cells=[40,40]",
    "env.layout.num_targets=40", "env.layout.num_obstacles=3", "env.layout.num_center_obstacles=1",
    "env.layout.spawn_radius=5", "env.layout.center_obstacle_radius=10", "env.layout.mode=rich",
    "algo.batch_size=720", "train.seed=0",
]


def test_default_learner_beats_random():
    torch.set_num_threads(2)
    iterations = 30
    cfg = load_config(ROOT / "configs" / "default.yaml", SMALL)
    env = make_env(cfg.env)
    learner = PPO(cfg.algo, cfg.env, "cpu", seed=0)
    obs = env.reset(0)
    steps = cfg.algo.rollout_steps(cfg.env)
    for it in range(iterations):
        learner.set_progress(it / iterations)
        buf, obs, _ = learner.collect(env, obs, steps)
        learner.update(buf)
    trained = evaluate(Policy(learner.actor), cfg.env, episodes=16, seed=123, trajectories=False)
    random = evaluate(RandomPolicy(cfg.env.max_action, seed=0), cfg.env, episodes=16, seed=123, trajectories=False)
    ours = np.mean([r["targets_explored"] for r in trained.records])
    base = np.mean([r["targets_explored"] for r in random.records])
    print(f"targets explored: trained {ours:.1f}, random {base:.1f}")
    assert ours > 1.5 * base and ours - base > 3, (ours, base)
