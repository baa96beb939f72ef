"""The diffdrive rover's speed and fidelity levers, one table from one run; prints markdown (and --json).

Each row is one setting of the diffdrive rover. Speed: guidance steps per second of one env (7 rovers,
140 targets, 15 rocks, LIDAR and --occupancy grid, 0.5 s guidance steps, random setpoints, as in
scripts/bench_mujoco.py) with the process pinned to one core, per wall-clock second and per second of
this process's CPU time (the fairer number on a shared machine); each the median of --repeats timed
runs that alternate between all rows, in a fresh shuffled order each round, so that the shared
machine's drifts hit every row alike. Gap: how far its guidance steps end from a 0.0005 s simulation of
the same setting (scripts/timestep_convergence.py), the largest over the three 1.5 s steps of that
script's two rovers, over its first step alone, and over the first step of --moves random setpoint
pairs (a rover's first move after a reset: later moves can drift apart at any timestep wherever the
go-to-goal controller's choice between driving forwards and backwards flips).

"old" is the rover before issue #13 (plain velocity servos whose speed command steps every 0.02 s,
casters that take the ground's friction, no motor inertia, 0.002 s, heading gain 6, turn limit 6 rad/s);
the "old, 0.01 s ->" rows add the levers to the old rover at 0.01 s one at a time, the last being the
default ("new"); the "new:" rows move one lever of the default. The last line is the new / old speed
ratio of this run, from --pairs back-to-back runs of the two.

    .venv/bin/python scripts/bench_diffdrive.py [--repeats 5] [--steps 40] [--moves 10] [--cpu 0]
        [--occupancy raster|rendered] [--only PREFIX ... | --pair] [--pairs 15]
        [--markdown results/diffdrive_speed.md] [--json out.json]
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import tempfile
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

os.environ.setdefault("MUJOCO_GL", "egl")
os.environ.setdefault("PYOPENGL_PLATFORM", os.environ["MUJOCO_GL"])
sys.path.insert(0, str(Path(__file__).resolve().parent))

import mujoco  # noqa: E402
import numpy as np  # noqa: E402
from bench_mujoco import cpu_times, env_config, pinned, steal_percent  # noqa: E402
from timestep_convergence import REFERENCE_TIMESTEP, apply_options, end_positions  # noqa: E402

from mjswarm.envs import make_env  # noqa: E402
from mjswarm.envs.mujoco_config import MujocoConfig  # noqa: E402
from mjswarm.resources import rover_asset  # noqa: E402

WHEELS = ("wheel_left", "wheel_right")
CASTERS = ("caster_front", "caster_back")


@dataclass(frozen=True)
class Setting:
    """One row: edits of the packaged diffdrive asset, env.mujoco overrides and MuJoCo options."""

    name: str
    asset: dict[str, Any] = field(default_factory=dict)
    """armature (wheel hinges, kg m^2), damping (wheel hinges), caster_priority (0: the ground's
    friction applies to the casters), caster_z (caster centre below the axle, m), ramp (False: plain
    velocity servos, the speed is the command), ground_only (wheels and casters collide with the ground only),
    cylinder_wheels (wheels touch as 0.3 x 0.08 m cylinders instead of spheres)."""
    mujoco: dict[str, Any] = field(default_factory=dict)
    """env.mujoco fields (timestep, control_period, integrator, heading_gain, ...)."""
    options: dict[str, Any] = field(default_factory=dict)
    """model.opt fields set on the compiled scene (cone, noslip_iterations, iterations, ...)."""


OLD_ASSET = {"armature": 0.0, "caster_priority": 0, "ramp": False}
OLD_MUJOCO = {"timestep": 0.002, "control_period": 0.02, "heading_gain": 6.0, "max_turn_rate": 6.0}
DEFAULTS = MujocoConfig()
NEW = f"new (old, 0.01 s -> + {DEFAULTS.control_period:g} s control period)"
"""The defaults: the last rung of the ladder."""
ELLIPTIC = int(mujoco.mjtCone.mjCONE_ELLIPTIC)
SPARSE = int(mujoco.mjtJacobian.mjJAC_SPARSE)


def settings() -> list[Setting]:
    """The rows of the table, in order."""
    old, old_mj, d = OLD_ASSET, OLD_MUJOCO, DEFAULTS
    armature = float(mujoco.MjModel.from_xml_path(str(rover_asset("diffdrive.xml"))).dof_armature[-1])
    at_10ms = {**old_mj, "timestep": 0.01}
    ladder = [
        Setting("old", old, old_mj),
        Setting("old, 0.005 s", old, {**old_mj, "timestep": 0.005}),
        Setting("old, 0.01 s", old, at_10ms),
        Setting("old, 0.01 s -> frictionless casters", {**old, "caster_priority": 2}, at_10ms),
        Setting(f"old, 0.01 s -> + motor inertia {armature:g} kg m^2",
                {**old, "caster_priority": 2, "armature": armature}, at_10ms),
        Setting(f"old, 0.01 s -> + wheel speeds ramped in MuJoCo, {d.wheel_accel:g} m/s^2, braking-limited", {},
                at_10ms),
        Setting(f"old, 0.01 s -> + heading gain {d.heading_gain:g}, turn limit {d.max_turn_rate:g} rad/s", {},
                {**at_10ms, "heading_gain": d.heading_gain, "max_turn_rate": d.max_turn_rate}),
        Setting(NEW, {}, {}),
    ]
    one_at_a_time = [
        Setting("new: 0.002 s", mujoco={"timestep": 0.002}),
        Setting("new: 0.005 s", mujoco={"timestep": 0.005}),
        Setting("new: 0.02 s", mujoco={"timestep": 0.02}),
        Setting("new: no motor inertia", {"armature": 0.0}),
        Setting("new: motor inertia 0.5 kg m^2", {"armature": 0.5}),
        Setting("new: casters take the ground's friction", {"caster_priority": 0}),
        Setting("new: casters on the ground", {"caster_z": -0.2}),
        Setting("new: wheels, casters collide with the ground only", {"ground_only": True}),
        Setting("new: cylinder wheels", {"cylinder_wheels": True}),
        Setting("new: plain velocity servos", {"ramp": False}),
        Setting("new: wheel accel 5 m/s^2", mujoco={"wheel_accel": 5.0}),
        Setting("new: heading gain 6, turn limit 6 rad/s", mujoco={"heading_gain": 6.0, "max_turn_rate": 6.0}),
        Setting("new: control period 0.05 s", mujoco={"control_period": 0.05}),
        Setting("new: control period 0.2 s", mujoco={"control_period": 0.2}),
        Setting("new: Euler", mujoco={"integrator": "Euler"}),
        Setting("new: implicit", mujoco={"integrator": "implicit"}),
        Setting("new: elliptic cones", options={"cone": ELLIPTIC}),
        Setting("new: noslip 10 iterations", options={"noslip_iterations": 10}),
        Setting("new: 10 solver + 10 line-search iterations", options={"iterations": 10, "ls_iterations": 10}),
        Setting("new: solver tolerance 1e-4", options={"tolerance": 1e-4}),
        Setting("new: sparse Jacobian", options={"jacobian": SPARSE}),
    ]
    return ladder + one_at_a_time


def rover_variant(asset: dict[str, Any], folder: Path) -> Path | None:
    """The packaged diffdrive MJCF with ``asset``'s edits written to ``folder`` (None: no edits)."""
    if not asset:
        return None
    spec = mujoco.MjSpec.from_file(str(rover_asset("diffdrive.xml")))
    for name in ("left", "right"):
        joint = spec.joint(name)
        if "armature" in asset:
            joint.armature = asset["armature"]
        if "damping" in asset:
            joint.damping[0] = asset["damping"]
    for name in CASTERS:
        geom = spec.geom(name)
        if "caster_priority" in asset:
            geom.priority = asset["caster_priority"]
        if "caster_z" in asset:
            geom.pos[2] = asset["caster_z"]
    if asset.get("cylinder_wheels"):
        for name in WHEELS:  # the tyre's own shape: a cylinder whose axis is the hinge (y)
            geom = spec.geom(name)
            geom.type = mujoco.mjtGeom.mjGEOM_CYLINDER
            geom.size = [0.3, 0.08, 0.0]
            geom.quat = [np.sqrt(0.5), np.sqrt(0.5), 0.0, 0.0]
    if asset.get("ground_only"):
        # contype 0, conaffinity 1: they meet the ground (contype 1) but never each other.
        for name in WHEELS + CASTERS:
            spec.geom(name).contype = 0
    if asset.get("ramp", True) is False:
        for act in spec.actuators:  # velocity servo on ctrl itself: torque = kv (ctrl - wheel speed)
            act.dyntype = mujoco.mjtDyn.mjDYN_NONE
            act.actlimited = mujoco.mjtLimited.mjLIMITED_FALSE
            act.actearly = False
    path = Path(tempfile.mkstemp(suffix=".xml", dir=folder)[1])
    path.write_text(spec.to_xml())
    return path


def mujoco_overrides(setting: Setting, rover_file: Path | None) -> dict[str, Any]:
    return {**setting.mujoco, **({"rover_file": str(rover_file)} if rover_file else {})}


def timestep_of(overrides: dict[str, Any]) -> float:
    cfg = env_config("diffdrive", "raster").mujoco
    for key, value in overrides.items():
        setattr(cfg, key, value)
    return cfg.physics_timestep


def fidelity(setting: Setting, rover_file: Path | None, moves: int, cache: dict) -> dict[str, float]:
    """Gaps (m) to a 0.0005 s simulation with the same setting: the script's three steps, and first moves."""
    over = mujoco_overrides(setting, rover_file)
    timestep = timestep_of(over)
    ref_over = {k: v for k, v in over.items() if k != "timestep"}
    key = json.dumps([setting.asset, ref_over, setting.options], sort_keys=True)
    rng = np.random.default_rng(0)
    scenarios = [None] + [rng.uniform(-2.0, 2.0, (1, 2, 2)) for _ in range(moves)]
    out = []
    for k, offsets in enumerate(scenarios):
        kw = {} if offsets is None else {"offsets": offsets}
        if (key, k) not in cache:  # rows that differ only in timestep share the reference
            cache[key, k] = end_positions("diffdrive", REFERENCE_TIMESTEP, ref_over, setting.options, **kw)
        ends = end_positions("diffdrive", timestep, over, setting.options, **kw)
        out.append(np.linalg.norm(ends - cache[key, k], axis=-1).max(axis=1))
    script = out[0]
    return {
        "gap_3_steps_m": float(script.max()),
        "gap_first_step_m": float(script[0]),
        "gap_first_moves_m": float(max(g[0] for g in out[1:])) if moves else float("nan"),
    }


class Timed:
    """One env of a setting, stepped in timed runs that alternate with the other settings'."""

    def __init__(self, setting: Setting, rover_file: Path | None, occupancy: str = "raster", seed: int = 0) -> None:
        cfg = env_config("diffdrive", occupancy)
        for key, value in mujoco_overrides(setting, rover_file).items():
            setattr(cfg.mujoco, key, value)
        cfg.mujoco.validate()
        self.cfg = cfg
        self.env = make_env(cfg)
        self.env.reset(seed=seed)
        apply_options(self.env, setting.options)
        self.options = setting.options
        self.rng = np.random.default_rng(seed)
        self.wall: list[float] = []
        self.cpu: list[float] = []
        self.resets = 0
        self.last = (float("nan"), float("nan"))
        self.run(5, record=False)  # warm-up: caches, first contacts

    def run(self, steps: int, record: bool = True) -> None:
        actions = self.rng.uniform(-2.0, 2.0, (steps, 1, self.cfg.num_agents, 2))
        start, cpu_start = time.perf_counter(), time.process_time()
        for a in actions:
            result = self.env.step(a)
            self.resets += int(result.info["physics_reset"].sum())
        self.last = (steps / (time.perf_counter() - start), steps / (time.process_time() - cpu_start))
        """(steps per wall second, per CPU second) of this run."""
        if record:
            self.wall.append(self.last[0])
            self.cpu.append(self.last[1])

    def close(self) -> None:
        self.env.close()


def markdown(rows: list[dict[str, Any]], meta: dict[str, Any]) -> str:
    lines = [
        "| setting | timestep (s) | control period (s) | guidance steps/s | per CPU s | gap, 3 steps (m) "
        "| gap, first step (m) | gap, first moves (m) | physics resets |",
        "| --- | --- | --- | --- | --- | --- | --- | --- | --- |",
    ]
    for r in rows:
        lines.append(
            f"| {r['setting']} | {r['timestep_s']:g} | {r['control_period_s']:g} | {r['guidance_steps_per_s']:.0f} "
            f"| {r['guidance_steps_per_cpu_s']:.0f} | {r['gap_3_steps_m']:.3f} | {r['gap_first_step_m']:.3f} "
            f"| {r['gap_first_moves_m']:.3f} | {r['physics_resets']} |"
        )
    lines.append("")
    q1, q3 = meta["ratio_cpu_quartiles"]
    lines.append(
        f"Speeds: medians of {meta['repeats']} runs of {meta['steps']} steps per row, {meta['occupancy']} occupancy; "
        f"load average {meta['load_average_at_start']}, CPU steal {meta['cpu_steal_percent']}%. "
        f"new / old: {meta['ratio_cpu']:.2f}x guidance steps per CPU second (quartiles {q1:.2f}-{q3:.2f}), "
        f"{meta['ratio_wall']:.2f}x per wall second: medians over {meta['pairs']} back-to-back pairs of runs."
    )
    return "\n".join(lines)


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--steps", type=int, default=40, help="env steps per timed run")
    p.add_argument("--repeats", type=int, default=5, help="timed runs per setting; the median is printed")
    p.add_argument("--moves", type=int, default=10, help="random first moves in the gap_first_moves column")
    p.add_argument("--cpu", type=int, default=0, help="the core the speed runs are pinned to")
    p.add_argument("--occupancy", choices=["raster", "rendered"], default="raster",
                   help="the critic's grid in the speed runs (rendered: EGL segmentation, ~2-3 ms a step either rover)")
    p.add_argument("--only", nargs="+", help="settings whose name starts with one of these (old and new always run)")
    p.add_argument("--pair", action="store_true", help="only the old and the new rover: the ratio alone")
    p.add_argument("--pairs", type=int, default=15, help="back-to-back old/new runs the ratio is the median of")
    p.add_argument("--markdown", type=Path, help="also write the table to this file, the command on top")
    p.add_argument("--json", type=Path, help="also write the rows as JSON")
    args = p.parse_args()
    chosen = settings()
    if args.pair:
        chosen = [s for s in chosen if s.name in ("old", NEW)]
    elif args.only:
        chosen = [s for s in chosen if s.name in ("old", NEW)
                  or any(s.name.startswith(o) for o in args.only)]
    load, jiffies = os.getloadavg()[0], cpu_times()
    with tempfile.TemporaryDirectory() as tmp:
        files = {s.name: rover_variant(s.asset, Path(tmp)) for s in chosen}
        cache: dict = {}
        gaps = {s.name: fidelity(s, files[s.name], args.moves, cache) for s in chosen}
        with pinned(args.cpu):
            timed = {s.name: Timed(s, files[s.name], args.occupancy) for s in chosen}
            try:
                order = np.random.default_rng(0)
                for _ in range(args.repeats):  # alternate in a fresh order: drifts hit every row alike
                    for name in order.permutation(list(timed)):
                        timed[name].run(args.steps)
                # The ratio from back-to-back pairs: a round of the table takes seconds, in which the
                # shared machine's speed moves by more than the rows differ.
                pairs = []
                old_t, new_t = timed["old"], timed[NEW]
                for _ in range(args.pairs):
                    old_t.run(args.steps, record=False)
                    wall_old, cpu_old = old_t.last
                    new_t.run(args.steps, record=False)
                    wall_new, cpu_new = new_t.last
                    pairs.append((wall_new / wall_old, cpu_new / cpu_old))
            finally:
                for t in timed.values():
                    t.close()
    rows = []
    for s in chosen:
        t = timed[s.name]
        rows.append({
            "setting": s.name, "timestep_s": t.cfg.mujoco.physics_timestep,
            "control_period_s": t.cfg.mujoco.control_period,
            "guidance_steps_per_s": float(np.median(t.wall)), "guidance_steps_per_cpu_s": float(np.median(t.cpu)),
            **gaps[s.name], "physics_resets": t.resets,
        })
    ratios = np.array(pairs)
    meta = {
        "ratio_wall": float(np.median(ratios[:, 0])), "ratio_cpu": float(np.median(ratios[:, 1])),
        "ratio_cpu_quartiles": np.percentile(ratios[:, 1], [25, 75]).round(2).tolist(), "pairs": args.pairs,
        "repeats": args.repeats, "steps": args.steps, "occupancy": args.occupancy,
        "load_average_at_start": round(load, 2),
        "cpu_steal_percent": steal_percent(jiffies, cpu_times()), "reference_timestep_s": REFERENCE_TIMESTEP,
    }
    table = markdown(rows, meta)
    print(table)
    if args.markdown is not None:
        argv = sys.argv[1:]
        if "--json" in argv:  # a scratch file, not part of what the table needs
            k = argv.index("--json")
            argv = argv[:k] + argv[k + 2:]
        command = "    .venv/bin/python scripts/bench_diffdrive.py " + " ".join(argv)
        about = "\n\n".join(__doc__.split("\n\n")[1:3])
        args.markdown.write_text(f"# Diffdrive rover: speed and fidelity levers\n\n{command}\n\n{about}\n\n{table}\n")
    if args.json is not None:
        args.json.write_text(json.dumps({"rows": rows, **meta}, indent=1))


if __name__ == "__main__":
    main()
