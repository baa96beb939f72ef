"""Where the MuJoCo LIDAR's time goes: the whole scan and each channel's casts, per environment step; writes JSON.

On a slide batch of --envs worlds (after a few random steps): ``MujocoSwarmEnv._scan_lidar`` as the step runs it,
then each channel's 7 ``mj_multiRay`` casts per world alone (no cull), and a target-channel cast broken down:
its fixed cost (every marker eliminated by the group filter, one beam), the per-geom bounding angles of the
markers within range (one beam at the LIDAR's range against the same with a zero range), and the rest of its
beams. The numbers behind issue #20's LIDAR lever; ratios within one run, not absolute speeds, carry over.

    .venv/bin/python scripts/bench_lidar.py [--envs 16] [--repeats 200] [--out FILE]
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from collections.abc import Callable

import mujoco
import numpy as np

from mjswarm.config import load_config
from mjswarm.envs import make_env


def per_env_us(fn: Callable[[], object], repeats: int, envs: int) -> float:
    fn()
    start = time.perf_counter()
    for _ in range(repeats):
        fn()
    return (time.perf_counter() - start) / repeats / envs * 1e6


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--envs", type=int, default=16)
    p.add_argument("--repeats", type=int, default=200)
    p.add_argument("--out", help="JSON file (default: stdout only)")
    args = p.parse_args(argv)
    e = args.envs
    cfg = load_config("configs/mujoco/slide.yaml", [f"env.num_envs={e}", "env.occupancy=raster",
                                                    "env.mujoco.workers=1", "algo.name=ippo",
                                                    "env.occupancy_grid=false"]).env
    env = make_env(cfg)
    try:
        env.reset(seed=0)
        rng = np.random.default_rng(0)
        for _ in range(5):
            env.step(rng.uniform(-2, 2, (e, cfg.num_agents, 2)))
        lidar = env.lidar
        views = [w.lidar_view(p) for w, p in zip(env.worlds, env.positions, strict=True)]
        out: dict = {"envs": e, "rovers": cfg.num_agents, "beams": lidar.num_beams,
                     "scan_us_per_env_step": per_env_us(env._scan_lidar, args.repeats, e)}

        def casts(channel: int, nray: int, groups: np.ndarray, cutoff: float) -> Callable[[], None]:
            gid, dist = np.empty(nray, np.int32), np.empty(nray)
            pnt = np.array([0.0, 0.0, lidar.beam_height])

            def run() -> None:
                for view, positions in zip(views, env.positions, strict=True):
                    ch = view.channels[channel]
                    exclude = ch.exclude.tolist()
                    for i in range(len(positions)):
                        pnt[:2] = positions[i]
                        mujoco.mj_multiRay(ch.model, ch.data, pnt, lidar._vec[:3 * nray], groups, 1, exclude[i], gid,
                                           dist, None, nray, cutoff)
            return run

        names = ("rovers", "targets", "obstacles")
        for c, name in enumerate(names):
            run = casts(c, lidar.num_beams, lidar.channel_groups[c], lidar.max_range)
            out[f"{name}_channel_us_per_env_step"] = per_env_us(run, args.repeats, e)
            out[f"{name}_geoms"] = int(views[0].channels[c].model.ngeom)
        per_cast = cfg.num_agents  # casts per world and channel
        none = np.zeros(6, np.uint8)
        fixed = per_env_us(casts(1, 1, none, lidar.max_range), args.repeats, e) / per_cast
        near = per_env_us(casts(1, 1, lidar.channel_groups[1], lidar.max_range), args.repeats, e) / per_cast
        zero = per_env_us(casts(1, 1, lidar.channel_groups[1], 1e-9), args.repeats, e) / per_cast
        whole = out["targets_channel_us_per_env_step"] / per_cast
        out["target_cast_us"] = {"whole": whole, "fixed_one_beam_all_filtered": fixed,
                                 "bounding_angles_in_range": near - zero, "beams_after_the_first": whole - near}
        print(json.dumps(out, indent=1))
        if args.out:
            with open(args.out, "w") as f:
                json.dump(out, f, indent=1)
        return 0
    finally:
        env.close()


if __name__ == "__main__":
    sys.exit(main())
