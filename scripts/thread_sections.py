"""Where a batch of MuJoCo environments spends a step on 1 and 2 physics threads; prints one JSON object.

For --envs slide envs (raster occupancy, bench_mujoco's configuration) stepped --steps times with random actions,
per thread count: the wall time of the guidance section (``_apply_guidance``), the LIDAR section (``_scan_lidar``)
and the rest of the step (the serial task rules, features and grid); inside the sections, summed over the threads,
the time in native calls (physics chunks, end-state kinematics, contact pairs, casts) and the rest of each
thread's time (its Python and, on 2 threads, its waits for the GIL and for helped items); and, on 2 threads, how
much longer the slower thread's guidance took than the mean of the two, per step (``imbalance``: what the faster
one waited). Wrapping the calls costs a little time; read the shares, not the rates.

    .venv/bin/python scripts/thread_sections.py [--envs 16] [--steps 600]
"""

from __future__ import annotations

import argparse
import collections
import json
import sys
import threading
import time
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "scripts"))

import numpy as np  # noqa: E402
from bench_mujoco import env_config, timed_run, warm_up  # noqa: E402

import mjswarm.envs.mujoco.env as mujoco_env  # noqa: E402
import mjswarm.envs.mujoco.guidance as guidance  # noqa: E402
import mjswarm.sensing.mujoco_lidar as mujoco_lidar  # noqa: E402
from mjswarm.envs import make_env  # noqa: E402

NATIVE = {"physics": (guidance, "step_worlds"), "kinematics": (guidance, "kinematics_worlds"),
          "contact_pairs": (guidance, "add_touching_pairs"), "casts": (mujoco_lidar, "cast_worlds")}
SECTIONS = {"guidance": "_apply_guidance", "lidar": "_scan_lidar"}
THREAD_PARTS = {"guidance_threads": (mujoco_env, "guide_worlds"),
                "lidar_threads": (mujoco_env.MujocoSwarmEnv, "_scan_worlds")}


def timed(owner: Any, name: str, key: str, seconds: dict[str, float], calls: list | None = None) -> None:
    """Wrap ``owner.name`` to add its wall time to ``seconds[key]`` (and each call's to ``calls``)."""
    inner = getattr(owner, name)

    def wrapper(*args: Any, **kwargs: Any) -> Any:
        start = time.perf_counter()
        try:
            return inner(*args, **kwargs)
        finally:
            spent = time.perf_counter() - start
            seconds[key] += spent
            if calls is not None:
                calls.append((threading.get_ident(), spent))

    setattr(owner, name, wrapper)


def measure(envs: int, steps: int, threads: int) -> dict[str, float]:
    """The breakdown of ``steps`` steps of ``envs`` envs on ``threads`` physics threads (the wrapped calls are put
    back afterwards)."""
    targets = [*NATIVE.values(), *THREAD_PARTS.values()] + [(mujoco_env.MujocoSwarmEnv, n) for n in SECTIONS.values()]
    originals = [(owner, name, getattr(owner, name)) for owner, name in targets]
    seconds: dict[str, float] = collections.defaultdict(float)
    calls: list[tuple[int, float]] = []
    for key, (owner, name) in NATIVE.items():
        timed(owner, name, key, seconds)
    for key, name in SECTIONS.items():
        timed(mujoco_env.MujocoSwarmEnv, name, key, seconds)
    for key, (owner, name) in THREAD_PARTS.items():
        timed(owner, name, key, seconds, calls if key == "guidance_threads" else None)
    cfg = env_config("slide", "raster", envs, threads=threads)
    env = make_env(cfg)
    try:
        rng = warm_up(env, cfg, 0)
        seconds.clear()
        calls.clear()
        start = time.perf_counter()
        timed_run(env, cfg, rng, steps)
        total = time.perf_counter() - start
    finally:
        env.close()
        for owner, name, inner in originals:
            setattr(owner, name, inner)
    native_guidance = seconds["physics"] + seconds["kinematics"] + seconds["contact_pairs"]
    out = {"total_s": total, "guidance_s": seconds["guidance"], "lidar_s": seconds["lidar"],
           "serial_s": total - seconds["guidance"] - seconds["lidar"],
           "guidance_native_s": native_guidance, "guidance_other_s": seconds["guidance_threads"] - native_guidance,
           "lidar_native_s": seconds["casts"], "lidar_other_s": seconds["lidar_threads"] - seconds["casts"]}
    if threads == 2 and calls:
        per_step = np.array([s for _, s in calls[: len(calls) // 2 * 2]]).reshape(-1, 2)
        out["imbalance"] = float(per_step.max(axis=1).sum() / per_step.mean(axis=1).sum() - 1)
    return {k: round(v, 3) for k, v in out.items()}


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--envs", type=int, default=16, help="environments in the batch (a training's 16)")
    p.add_argument("--steps", type=int, default=600, help="timed env steps per thread count")
    args = p.parse_args(argv)
    print(json.dumps({f"threads_{t}": measure(args.envs, args.steps, t) for t in (1, 2)}))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
