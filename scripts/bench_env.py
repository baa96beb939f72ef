"""Kinematic environment throughput with LIDAR and occupancy (7 rovers, 140 targets, 15 rocks).

Prints one JSON object: agent_steps_per_s keyed by E, steps including auto-resets, on one
core (numpy and torch pinned to one thread); the same with the default policy input
(``agent_steps_per_s_with_features``: own position, last action, time and the coverage memory of
configs/default.yaml); and the bytes the critic input costs per agent-sample when the shared
uint8 grid is stored once per env step.

    python scripts/bench_env.py [--envs 1 64] [--steps 300]
"""

from __future__ import annotations

import argparse
import json
import os

for var in ("OMP_NUM_THREADS", "MKL_NUM_THREADS", "OPENBLAS_NUM_THREADS"):
    os.environ[var] = "1"

import time  # noqa: E402

import numpy as np  # noqa: E402

from mjswarm.envs import EnvConfig, make_env  # noqa: E402
from mjswarm.envs.features import FeatureConfig  # noqa: E402
from mjswarm.learn.buffer import RolloutBuffer  # noqa: E402

THESIS_BYTES_PER_AGENT_SAMPLE = 4 * 100 * 100 * 4  # float32 4 x 100 x 100 tensor per agent-sample


DEFAULT_FEATURES = FeatureConfig(position=True, last_action=True, time=True, coverage=True)


def measure(num_envs: int, steps: int, seed: int = 0, features: FeatureConfig | None = None) -> float:
    cfg = EnvConfig(num_envs=num_envs, num_agents=7, occupancy_grid=True, features=features or FeatureConfig())
    env = make_env(cfg)
    env.reset(seed)
    rng = np.random.default_rng(seed)
    actions = rng.uniform(-2, 2, size=(steps, num_envs, 7, 2))
    for a in actions[:10]:  # warm-up
        env.step(a)
    start = time.perf_counter()
    for a in actions:
        env.step(a)
    elapsed = time.perf_counter() - start
    return num_envs * cfg.num_agents * steps / elapsed


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--envs", type=int, nargs="+", default=[1, 64])
    p.add_argument("--steps", type=int, default=300, help="steps per measurement (>= 3 episodes of 100)")
    args = p.parse_args()
    cfg = EnvConfig()
    # What MAPPO's rollout buffer really allocates for the critic's input (shared uint8 grid once
    # per env step, plus positions for the self channel), per agent-sample of a 4,900-sample batch.
    buf = RolloutBuffer(100, 7, cfg.num_agents, cfg.obs_dim, (3, cfg.grid_cells[1], cfg.grid_cells[0]))
    shared = (buf.grid.nbytes + buf.positions.nbytes) / (100 * 7 * cfg.num_agents)
    out = {
        "agent_steps_per_s": {str(e): round(measure(e, args.steps), 1) for e in args.envs},
        "agent_steps_per_s_with_features": {
            str(e): round(measure(e, args.steps, features=DEFAULT_FEATURES), 1) for e in args.envs
        },
        "critic_bytes_per_agent_sample": round(shared, 1),
        "thesis_bytes_per_agent_sample": THESIS_BYTES_PER_AGENT_SAMPLE,
        "storage_ratio": round(THESIS_BYTES_PER_AGENT_SAMPLE / shared, 1),
    }
    print(json.dumps(out))


if __name__ == "__main__":
    main()
