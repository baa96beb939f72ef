"""How far do warp worlds part from the mujoco backend in a few guidance steps, against how far the mujoco backend
parts from itself when its start poses are nudged by float32 rounding? Writes JSON and a table.

Per rung (presets configs/mujoco/*.yaml) and layout seed, both backends reset the same 4 layouts of 7 rovers and take
the same random guidance actions for --steps steps; --nudges more mujoco-backend copies start from its twin's state
with every qpos nudged by N(0, 4 um) (float32's rounding at 50 m), each with its own draw. For every rover that
touched no rock or wall on either backend it reports the distance to the mujoco rover: warp's gap and the nudged
copies' (the reference's own sensitivity, pooled over the copies), as percentiles over rovers and seeds.

    MJSWARM_WARP_CACHE=/work/warpcache .venv/bin/python scripts/warp_terrain_gap.py --out results/warp/terrain_gap.json
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import mujoco
import numpy as np

from mjswarm.atomic import atomic_write_text
from mjswarm.config import load_config
from mjswarm.envs import make_env

SETS = ["env.num_envs=4", "env.occupancy_grid=false", "algo.name=ippo", "env.occupancy=raster"]
RUNGS = ("slide", "diffdrive", "terrain", "diffdrive_terrain")
PERCENTILES = (50, 90, 95, 100)
NUDGE_M = 4e-6


def gaps(rung: str, seeds: list[int], steps: int, nudges: int) -> dict:
    """Warp's and the nudged copies' distances (m) to the mujoco rovers after ``steps`` steps, untouched rovers."""
    config = f"configs/mujoco/{rung}.yaml"
    reference = make_env(load_config(config, SETS).env)
    nudged = [make_env(load_config(config, SETS).env) for _ in range(nudges)]
    warp = make_env(load_config(config, [*SETS, "env.backend=warp"]).env)
    warp_gap, nudge_gap, touched_count = [], [], 0
    for seed in seeds:
        for env in (reference, warp, *nudged):
            env.reset(seed)
        for k, copy in enumerate(nudged):
            noise = np.random.default_rng([seed, k])
            for world in copy.worlds:
                world.data.qpos[:] += noise.normal(0.0, NUDGE_M, world.data.qpos.shape)
                mujoco.mj_forward(world.model, world.data)
        rng = np.random.default_rng(0)
        touched = np.zeros(reference.positions.shape[:2], dtype=bool)
        for _ in range(steps):
            actions = rng.uniform(-1, 1, reference.positions.shape)
            ref, wrp = reference.step(actions), warp.step(actions)
            for copy in nudged:
                copy.step(actions)
            touched |= ref.info["collided"] | wrp.info["collided"]
        free = ~touched
        touched_count += int(touched.sum())
        warp_gap.append(np.linalg.norm(warp.positions - reference.positions, axis=-1)[free])
        nudge_gap += [np.linalg.norm(copy.positions - reference.positions, axis=-1)[free] for copy in nudged]
    for env in (reference, warp, *nudged):
        env.close()
    w, n = np.concatenate(warp_gap), np.concatenate(nudge_gap)
    pct = lambda x: {f"p{p}": round(float(np.percentile(x, p)), 4) for p in PERCENTILES}  # noqa: E731
    return {"rovers": int(w.size), "touched_excluded": touched_count, "warp_gap_m": pct(w), "nudged_gap_m": pct(n),
            "warp_over_5cm": round(float((w > 0.05).mean()), 3), "nudged_over_5cm": round(float((n > 0.05).mean()), 3)}


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--out", required=True)
    p.add_argument("--rungs", nargs="+", default=list(RUNGS), choices=RUNGS)
    p.add_argument("--seeds", type=int, default=6, help="layout seeds 3, 4, ... (4 layouts of 7 rovers each)")
    p.add_argument("--steps", type=int, default=3, help="guidance steps")
    p.add_argument("--nudges", type=int, default=4, help="nudged mujoco copies per layout seed")
    args = p.parse_args(argv)
    seeds = list(range(3, 3 + args.seeds))
    result = {"command": " ".join([".venv/bin/python scripts/warp_terrain_gap.py",
                                   *(argv if argv is not None else sys.argv[1:])]),
              "seeds": seeds, "steps": args.steps, "nudge_m": NUDGE_M, "nudges": args.nudges, "rungs": {}}
    lines = ["| rung | rovers | warp gap p50 / p90 / p95 / max (m) | nudged mujoco p50 / p90 / p95 / max (m) "
             "| > 5 cm warp / nudged |", "|---|---|---|---|---|"]
    for rung in args.rungs:
        r = result["rungs"][rung] = gaps(rung, seeds, args.steps, args.nudges)
        row = [" / ".join(f"{v:.3f}" for v in r[k].values()) for k in ("warp_gap_m", "nudged_gap_m")]
        lines.append(f"| {rung} | {r['rovers']} | {row[0]} | {row[1]} | "
                     f"{r['warp_over_5cm']:.1%} / {r['nudged_over_5cm']:.1%} |")
        print(lines[-1], file=sys.stderr, flush=True)
    result["table"] = lines
    out = Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    atomic_write_text(out, json.dumps(result, indent=1) + "\n")
    print("\n".join(lines))
    return 0


if __name__ == "__main__":
    sys.exit(main())
