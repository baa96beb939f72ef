"""Would MuJoCo 4's batched ray cast (``mujoco.batch.Batch.ray``) make the LIDAR cheaper?

One native, threaded call casts every rover's beams in every world, where the LIDAR today makes one
``mj_multiRay`` call per rover and channel (``mjswarm/sensing/mujoco_lidar.py``). This times, in one run on a
16-world slide batch, the whole current LIDAR (3 channels) against ``Batch.ray`` for the target channel alone,
and checks that the two agree on that channel's hits.

    .venv/bin/python scripts/bench_batch_ray.py [--repeats 50]
"""

from __future__ import annotations

import argparse
import json
import time

import mujoco.batch
import numpy as np

from mjswarm.config import load_config
from mjswarm.envs import make_env


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--repeats", type=int, default=50)
    p.add_argument("--envs", type=int, default=16)
    args = p.parse_args()
    cfg = load_config("configs/mujoco/slide.yaml", [f"env.num_envs={args.envs}", "env.occupancy_grid=false",
                                                    "algo.name=ippo"])
    env = make_env(cfg.env)
    env.reset(0)
    rng = np.random.default_rng(0)
    for _ in range(3):
        env.step(rng.uniform(-2, 2, (args.envs, cfg.env.num_agents, 2)))
    lidar, worlds, n, beams = env.lidar, env.worlds, cfg.env.num_agents, cfg.env.lidar_beams

    def timed(fn) -> float:
        fn()
        t0 = time.perf_counter()
        for _ in range(args.repeats):
            fn()
        return (time.perf_counter() - t0) / args.repeats

    current = timed(env._scan_lidar)
    positions = np.stack([w.data.xpos[w.rays.rays.shell_bodies][:, :2] for w in worlds])  # [E, N, 2]
    pnt = np.zeros((args.envs, n * beams, 3))
    pnt[..., :2] = np.repeat(positions, beams, axis=1)
    pnt[..., 2] = lidar.beam_height
    vec = np.broadcast_to(np.tile(lidar._vec.reshape(-1, 3), (n, 1)), pnt.shape).copy()
    groups = lidar.channel_groups[1]
    out = {"envs": args.envs, "current_lidar_ms": current * 1e3}
    for nthread in (1, 2):
        # world 0's target model in every simulation: the cost of the call, not a per-world layout
        batch = mujoco.batch.Batch(worlds[0].rays.rays.targets, nsim=args.envs, nthread=nthread, persistent=True)
        cast = lambda b=batch: b.ray(pnt, vec, geomgroup=groups, flg_static=True, bodyexclude=-1)  # noqa: E731
        out[f"batch_ray_target_channel_ms_nthread{nthread}"] = timed(cast) * 1e3
    # the whole LIDAR as three batched calls: each world's own channel models (set_models), the rover shells
    # posed per world through the mocap state, each rover's own shell excluded per ray
    rays = [w.rays for w in worlds]
    rover_batch = mujoco.batch.Batch(rays[0].rays.rovers, nsim=args.envs, nthread=2, persistent=True)
    rover_batch.set_models([r.rays.rovers for r in rays])
    mocap_pos, mocap_quat = rover_batch.bind("mocap_pos"), rover_batch.bind("mocap_quat")
    statics = []
    for part in ("targets", "obstacles"):
        b = mujoco.batch.Batch(getattr(rays[0].rays, part), nsim=args.envs, nthread=2, persistent=True)
        b.set_models([getattr(r.rays, part) for r in rays])
        statics.append(b)
    exclude = np.broadcast_to(np.repeat(np.arange(1, n + 1), beams), pnt.shape[:2]).copy()

    def batched_lidar() -> None:
        for i, w in enumerate(worlds):
            mocap_pos[i] = w.data.xpos[w.rays.rays.shell_bodies]
            mocap_quat[i] = w.data.xquat[w.rays.rays.shell_bodies]
        rover_batch.ray(pnt, vec, geomgroup=lidar.channel_groups[0], flg_static=True, bodyexclude=exclude)
        for b, g in zip(statics, lidar.channel_groups[1:], strict=True):
            b.ray(pnt, vec, geomgroup=g, flg_static=True, bodyexclude=-1)

    out["batch_ray_whole_lidar_ms_nthread2"] = timed(batched_lidar) * 1e3
    dist, _ = cast()
    w = worlds[0]
    channel = w.rays.view(w.model, w.data, w.index.rovers.bodies)[0][1]
    ref = lidar.scan([channel] * 3, positions[0])[:, 1]
    got = np.where((dist[0] >= 0) & (dist[0] <= lidar.max_range), dist[0], np.inf).reshape(n, beams)
    both = np.isfinite(ref) & np.isfinite(got)
    out["hits_agree"] = bool((np.isfinite(ref) == np.isfinite(got)).all())
    out["max_distance_difference"] = float(np.abs(ref[both] - got[both]).max()) if both.any() else 0.0
    print(json.dumps(out, indent=1))


if __name__ == "__main__":
    main()
