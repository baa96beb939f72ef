"""Guidance steps per second of the MuJoCo Warp backend (``env.backend: warp``) at several batch sizes, and the
default learner's agent-samples per second on it: what ``scripts/gpu_check.sh`` records on a CUDA device.

Per batch size E: the slide scene with 7 rovers on flat ground, LIDAR and the task included, random guidance
actions, ``--steps`` timed steps after two warm-up steps (the first compiles Warp's kernels, cached afterwards,
the second records the physics chunks as Warp graphs: ``env.mujoco.graph_capture``); at ``--eager-sizes`` the same
with every kernel launched one by one (graph capture off), for what the graphs save; then the same on terrain
(``configs/mujoco/terrain.yaml``: each world on its own heightfield) at
``--terrain-sizes``, its build time including every world's terrain drawn on the host (tens of ms a layout). Each
row also times one reset of every world (``reset_s``: new layouts drawn and written on the host) and the rate over
an episode of ``env.max_steps`` steps that ends in it (``guidance_steps_per_s_with_resets``), what training sees.
``--env-device`` says where the task's state and rules run (``env.device``): auto puts them beside the worlds on a
CUDA device and on the host elsewhere. The learner: a short ``mjswarm-train`` run of the default
MAPPO on the same backend and state, its samples_per_s from metrics.csv.

    .venv/bin/python scripts/bench_warp.py --sizes 4 16 --steps 2 --learner-samples 0 --out /tmp/warp.json
"""

from __future__ import annotations

import argparse
import csv
import json
import platform
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]


def device_name() -> str:
    import warp as wp

    device = wp.get_device()
    return f"{device.alias}: {getattr(device, 'name', platform.processor() or 'cpu')}"


def env_device(name: str) -> str:
    """``env.device`` for --env-device: auto is the Warp device's torch type on CUDA, the host elsewhere."""
    if name != "auto":
        return name
    import warp as wp

    return "cuda" if wp.get_device().is_cuda else "host"


ROLLOUT_STEPS = 16
"""Env steps per learner iteration: the batch is every world's 7 rovers for this many steps (more on a few worlds:
the batch holds at least one episode of the presets' 100 steps)."""

PRESETS = {"flat": "configs/mujoco/slide.yaml", "terrain": "configs/mujoco/terrain.yaml"}


def warp_sets(num_envs: int, state: str = "host", graph_capture: bool = True) -> list[str]:
    """The config overrides of a run on ``num_envs`` Warp worlds (the batch sized to them, so that any E
    validates)."""
    return [f"env.num_envs={num_envs}", "env.backend=warp", "env.occupancy=raster", f"env.device={state}",
            f"env.mujoco.graph_capture={str(graph_capture).lower()}",
            f"algo.batch_size={num_envs * 7 * max(ROLLOUT_STEPS, -(-100 // num_envs))}"]


def guidance_steps_per_s(num_envs: int, steps: int, state: str = "host", world: str = "flat",
                         graph_capture: bool = True) -> dict:
    from mjswarm.config import load_config
    from mjswarm.envs import make_env

    cfg = load_config(PRESETS[world], warp_sets(num_envs, state, graph_capture))
    t0 = time.perf_counter()
    env = make_env(cfg.env)
    env.reset(0)
    rng = np.random.default_rng(0)
    shape = (num_envs, cfg.env.num_agents, 2)
    for _ in range(2):  # warm-up: kernel loads and first launches, then the graphs' recording
        env.step(rng.uniform(-2, 2, shape))
    build = time.perf_counter() - t0
    t0 = time.perf_counter()
    for _ in range(steps):
        env.step(rng.uniform(-2, 2, shape))
    dt = time.perf_counter() - t0
    t0 = time.perf_counter()
    env.reset(1)  # every world's next episode: layouts drawn and written on the host, then the first scan
    reset = time.perf_counter() - t0
    env.close()
    episode = cfg.env.max_steps * dt / steps  # one episode of every world, stepped
    return {"num_envs": num_envs, "world": world, "graph_capture": graph_capture, "env_steps": steps, "seconds": dt,
            "build_and_warmup_s": build, "guidance_steps_per_s": num_envs * steps / dt, "reset_s": reset,
            "guidance_steps_per_s_with_resets": num_envs * cfg.env.max_steps / (episode + reset)}


LEARNER_CONFIG = "configs/default.yaml"


def learner_sets(samples: int, num_envs: int, state: str = "host") -> list[str]:
    return [*warp_sets(num_envs, state), f"train.total_samples={samples}", "train.progress=false",
            "train.tensorboard=false", "train.final_eval_episodes=0"]


def learner_samples_per_s(samples: int, device: str, num_envs: int, state: str = "host") -> float:
    """The default MAPPO on ``num_envs`` Warp worlds, ``ROLLOUT_STEPS`` env steps an iteration."""
    with tempfile.TemporaryDirectory() as tmp:
        cmd = [sys.executable, "-m", "mjswarm.cli.train", "--config", LEARNER_CONFIG, "--out", f"{tmp}/run",
               "--device", device, "--set", *learner_sets(samples, num_envs, state)]
        subprocess.run(cmd, cwd=ROOT, check=True)
        with open(f"{tmp}/run/metrics.csv", newline="") as f:
            rows = list(csv.DictReader(f))
    later = rows[1:] or rows  # the first iteration includes the kernel loads
    return float(np.mean([float(r["samples_per_s"]) for r in later]))


def gpu_memory_used_mib() -> float | None:
    """Memory in use on the Warp device now (None on a CPU)."""
    import warp as wp

    device = wp.get_device()
    return (device.total_memory - device.free_memory) / 2**20 if device.is_cuda else None


def parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--sizes", type=int, nargs="+", default=[256, 1024, 4096, 8192], help="batch sizes E")
    p.add_argument("--steps", type=int, default=5, help="timed guidance steps per size")
    p.add_argument("--eager-sizes", type=int, nargs="*", default=[256, 4096],
                   help="batch sizes on flat ground also measured without graph capture (none: skip)")
    p.add_argument("--terrain-sizes", type=int, nargs="*", default=[1024], help="batch sizes on terrain (none: skip)")
    p.add_argument("--learner-samples", type=int, default=200_000, help="0: skip the learner run")
    p.add_argument("--learner-envs", type=int, default=1024, help="Warp worlds of the learner run")
    p.add_argument("--device", default="auto", help="the learner's train.device")
    p.add_argument("--env-device", default="auto", help="env.device: host, cpu, cuda or auto (see above)")
    p.add_argument("--out", type=Path, default=ROOT / "results" / "benchmarks" / "gpu.json")
    return p


def main() -> None:
    args = parser().parse_args()
    state = env_device(args.env_device)
    out = {"device": device_name(), "command": " ".join(sys.argv), "env_device": state, "rows": [],
           "peak_gpu_memory_mib": None}
    args.out.parent.mkdir(parents=True, exist_ok=True)

    def save() -> None:  # after every measurement: a run cut short by its time limit keeps what it measured
        args.out.write_text(json.dumps(out, indent=1) + "\n")

    def measure(world: str, e: int, graph_capture: bool = True) -> None:
        row = guidance_steps_per_s(e, args.steps, state, world, graph_capture)
        row["gpu_memory_used_mib"] = gpu_memory_used_mib()
        out["rows"].append(row)
        used = [r["gpu_memory_used_mib"] for r in out["rows"] if r["gpu_memory_used_mib"] is not None]
        out["peak_gpu_memory_mib"] = max(used) if used else None
        print(json.dumps(row), flush=True)
        save()

    for e in args.sizes:
        measure("flat", e)
    if args.learner_samples:  # before the terrain rows: the targets are flat ground's
        out["learner_agent_samples_per_s"] = learner_samples_per_s(args.learner_samples, args.device,
                                                                   args.learner_envs, state)
        save()
    for e in args.eager_sizes:
        measure("flat", e, graph_capture=False)
    for e in args.terrain_sizes:
        measure("terrain", e)
    print(json.dumps(out, indent=1))


if __name__ == "__main__":
    main()
