"""The TorchRL environment against the raw batched environment it wraps; prints one JSON object.

Per task (default thesis_rich, kinematic) and E: env steps/s of ``SwarmEnv.step`` on numpy actions, and of
``make_torchrl_env``'s ``step`` + ``step_mdp`` on a TensorDict (what a collector does per step, finished swarms
reset through the ``_reset`` mask in both), timed in short turns (--steps each, --repeats turns of each, so
that both see the same machine speed on a shared host), medians; ``ratio`` is TorchRL's rate over the raw one
(1.0: the wrapper costs nothing). One core, one torch thread.

    .venv/bin/python scripts/bench_torchrl.py [--tasks thesis_rich] [--envs 64] [--steps 50] [--repeats 9]
"""

from __future__ import annotations

import argparse
import json
import os

for var in ("OMP_NUM_THREADS", "MKL_NUM_THREADS", "OPENBLAS_NUM_THREADS"):
    os.environ[var] = "1"

import time  # noqa: E402

import numpy as np  # noqa: E402
import torch  # noqa: E402

from mjswarm.envs import make_env  # noqa: E402
from mjswarm.torchrl import GROUP, make_torchrl_env  # noqa: E402


def raw_rate(env, actions: np.ndarray) -> float:
    start = time.perf_counter()
    for a in actions:
        result = env.step(a)
        done = result.terminated | result.truncated
        if done.any():
            env.reset_envs(np.flatnonzero(done))
    return actions.shape[0] * actions.shape[1] / (time.perf_counter() - start)


def torchrl_rate(env, actions: torch.Tensor) -> float:
    td = env.reset()
    start = time.perf_counter()
    for a in actions:
        td.set((GROUP, "action"), a)
        _, td = env.step_and_maybe_reset(td)
    return actions.shape[0] * actions.shape[1] / (time.perf_counter() - start)


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--tasks", nargs="+", default=["thesis_rich"])
    p.add_argument("--envs", type=int, nargs="+", default=[64])
    p.add_argument("--steps", type=int, default=50)
    p.add_argument("--repeats", type=int, default=9)
    args = p.parse_args()
    torch.set_num_threads(1)
    result: dict = {"env_steps_per_s": {}, "torchrl_env_steps_per_s": {}, "ratio": {}}
    for task in args.tasks:
        for e in args.envs:
            wrapped = make_torchrl_env(task=task, num_envs=e)
            raw = make_env(wrapped.cfg, autoreset=False)
            raw.reset(0)
            rng = np.random.default_rng(0)
            ma = wrapped.cfg.max_action
            actions = rng.uniform(-ma, ma, (args.steps, e, wrapped.cfg.num_agents, 2))
            tensors = torch.as_tensor(actions, dtype=torch.float32)
            raws, wraps = [], []
            for _ in range(args.repeats):
                raws.append(raw_rate(raw, actions))
                wraps.append(torchrl_rate(wrapped, tensors))
            key = f"{task}_E{e}"
            result["env_steps_per_s"][key] = round(float(np.median(raws)), 1)
            result["torchrl_env_steps_per_s"][key] = round(float(np.median(wraps)), 1)
            result["ratio"][key] = round(float(np.median(wraps) / np.median(raws)), 3)
            raw.close()
            wrapped.close()
    result["load_average_at_start"] = os.getloadavg()[0]
    print(json.dumps(result))


if __name__ == "__main__":
    main()
