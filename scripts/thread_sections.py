"""Where a batch of MuJoCo environments spends a step on 1 and 2 physics threads; prints one JSON object.

For --envs slide envs (raster occupancy, bench_mujoco's configuration) stepped --steps times with random actions,
per thread count: the wall time of the guidance section (``_apply_guidance``; on 2 threads it also starts the rover
and obstacle channels' casts), the LIDAR section (``_scan_lidar``) and the rest of the step (``serial_s``: the task
rules, features and grid); the caller's wall time in the native loops the physics threads run together (``team_s``:
physics chunks and casts, ``mjswarm.native_team``) and its time outside them (``caller_s``: the step's Python and
its few single-threaded native calls, which no second thread shortens); the time in those loops summed over the
threads (``native_thread_s``: on 2 threads, what both cores computed) and the caller's own native calls
(``serial_native_s``: the end of worlds stopped early, contact pairs); and on 2 threads how much longer the slower
thread stayed in a loop than the mean of the two (``imbalance``: what the faster one waited). Wrapping the calls
costs a little time; read the shares, not the rates.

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
import mjswarm.native_team as native_team  # noqa: E402
import mjswarm.sensing.mujoco_lidar as mujoco_lidar  # noqa: E402
from mjswarm.envs import make_env  # noqa: E402

LOOPS = {"physics": (guidance, "step_worlds"), "casts": (mujoco_lidar, "cast_worlds")}
"""The native loops the physics threads run together (each thread's calls timed)."""
SERIAL_NATIVE = {"finish": (guidance, "finish_worlds"), "contact_pairs": (guidance, "add_touching_pairs")}
SECTIONS = {"guidance": "_apply_guidance", "lidar": "_scan_lidar"}
TEAM = [(native_team.NativeTeam, "start"), (native_team.NativeTeam, "join")]
"""Where the caller is in the team's loops: ``run`` is ``start`` then ``join``; a team with helpers returns from
``start`` at once and enters the loop in ``join``, one without runs it in ``start``."""
_LOCK = threading.Lock()


def timed(owner: Any, name: str, key: str, seconds: dict[str, float], calls: list | None = None) -> None:
    """Wrap ``owner.name`` to add its wall time to ``seconds[key]`` (and each call's to ``calls``)."""
    inner = getattr(owner, name)

    def wrapper(*args: Any, **kwargs: Any) -> Any:
        start = time.perf_counter()
        try:
            return inner(*args, **kwargs)
        finally:
            spent = time.perf_counter() - start
            with _LOCK:  # the team's threads finish their loops at once
                seconds[key] += spent
                if calls is not None:
                    calls.append((threading.get_ident(), spent))

    setattr(owner, name, wrapper)


def measure(envs: int, steps: int, threads: int) -> dict[str, float]:
    """The breakdown of ``steps`` steps of ``envs`` envs on ``threads`` physics threads (the wrapped calls are put
    back afterwards)."""
    targets = [*LOOPS.values(), *SERIAL_NATIVE.values(), *TEAM]
    targets += [(mujoco_env.MujocoSwarmEnv, n) for n in SECTIONS.values()]
    originals = [(owner, name, getattr(owner, name)) for owner, name in targets]
    seconds: dict[str, float] = collections.defaultdict(float)
    team_runs: list[tuple[int, float]] = []
    loop_calls: list[tuple[int, float]] = []
    for key, (owner, name) in LOOPS.items():
        timed(owner, name, key, seconds, loop_calls)
    for key, (owner, name) in SERIAL_NATIVE.items():
        timed(owner, name, key, seconds)
    for key, name in SECTIONS.items():
        timed(mujoco_env.MujocoSwarmEnv, name, key, seconds)
    for owner, name in TEAM:
        timed(owner, name, "team", seconds, team_runs)
    cfg = env_config("slide", "raster", envs, threads=threads)
    env = make_env(cfg)
    try:
        rng = warm_up(env, cfg, 0)
        seconds.clear()
        team_runs.clear()
        loop_calls.clear()
        start = time.perf_counter()
        timed_run(env, cfg, rng, steps)
        total = time.perf_counter() - start
    finally:
        env.close()
        for owner, name, inner in originals:
            setattr(owner, name, inner)
    out = {"total_s": total, "guidance_s": seconds["guidance"], "lidar_s": seconds["lidar"],
           "serial_s": total - seconds["guidance"] - seconds["lidar"], "team_s": seconds["team"],
           "caller_s": total - seconds["team"], "native_thread_s": seconds["physics"] + seconds["casts"],
           "serial_native_s": seconds["finish"] + seconds["contact_pairs"]}
    if threads == 2 and loop_calls:
        # each team run enters its loop once per thread: consecutive pairs of loop calls are one run's
        per_run = np.array([s for _, s in loop_calls[: len(loop_calls) // 2 * 2]]).reshape(-1, 2)
        out["imbalance"] = float(per_run.max(axis=1).sum() / per_run.mean(axis=1).sum() - 1)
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
