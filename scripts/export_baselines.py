"""Export the trained baselines of an ablation grid as committed policies and a manifest.

    .venv/bin/mjswarm-ablate configs/ablations/baselines.yaml --resume --workers 1 --threads 1 --reuse results/thesis
    .venv/bin/python scripts/export_baselines.py [--grid configs/ablations/baselines.yaml] [--out results/baselines]

For every finished training cell, copies its actor-only policy file (``RUN/policy.pt``, ~140 KB)
to ``OUT/policies/<task>_<algo>_s<seed>.pt`` and writes ``OUT/manifest.json``::

    {"runs": [{"task", "algo", "seed", "checkpoint", "agent_samples", "wall_s", "command",
               "eval": {backend: {"targets_explored": mean, "ci95", "episodes", "command"}},
               "curve_flat": {...}}]}

``command`` is the ``mjswarm-train`` call that trains the same run outside the grid; each eval's
``command`` the ``mjswarm-eval`` call that reproduces its number. ``eval.kinematic_unseen`` runs that call itself
(``--check-seed``, the task's protocol otherwise): layouts of an evaluation seed no study or table had used when the
policies were exported, a check that the grid's own seed was not where a recipe was chosen. ``curve_flat`` compares the
training curve's last tenth with the tenth before it, as every grid report's "change over the last
10%" column does, so a reader sees whether it had flattened. Also writes ``OUT/baselines.md``, the table of
those numbers.
"""

from __future__ import annotations

import argparse
import contextlib
import io
import json
import shutil
import sys
import tempfile
from pathlib import Path
from typing import Any

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from mjswarm.ablate.analyses import last_two_tenths  # noqa: E402
from mjswarm.ablate.cells import expand  # noqa: E402
from mjswarm.ablate.grid import load_grid  # noqa: E402
from mjswarm.ablate.store import CellStore  # noqa: E402
from mjswarm.cli.eval import main as eval_main  # noqa: E402
from mjswarm.config import load_config  # noqa: E402
from mjswarm.stats import mean_ci95  # noqa: E402
from mjswarm.typedconfig import to_dict  # noqa: E402

TASK = "thesis_rich"
"""7 rovers, 140 targets, rich layouts, 100 steps, mixed reward (the thesis's Table 1)."""
CONFIGS = {"mappo": "configs/default.yaml", "ippo": "configs/ippo.yaml"}
RUN_ONLY = {"train.torch_threads", "train.progress", "train.tensorboard", "train.final_eval_episodes",
            "train.checkpoint_every", "train.device", "train.out_dir", "train.run_name", "train.log_every"}
"""Settings that change how a run is executed, not what it learns."""


def flat(data: dict[str, Any], prefix: str = "") -> dict[str, Any]:
    out: dict[str, Any] = {}
    for key, value in data.items():
        path = f"{prefix}{key}"
        if isinstance(value, dict):
            out.update(flat(value, path + "."))
        else:
            out[path] = value
    return out


def yaml_value(value: Any) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, (list, tuple)):
        return "[" + ",".join(yaml_value(v) for v in value) + "]"
    return str(value)


def train_command(algo: str, config: dict[str, Any]) -> str:
    """The mjswarm-train call whose resolved config equals ``config`` (up to RUN_ONLY settings)."""
    base = flat(to_dict(load_config(ROOT / CONFIGS[algo])))
    always = ("train.seed", "train.total_samples")  # spelled out even where they equal the preset's
    sets = [f"{k}={yaml_value(v)}" for k, v in flat(config).items()
            if k in always or (k not in RUN_ONLY and base.get(k) != v)]
    return f"mjswarm-train --config {CONFIGS[algo]} --set {' '.join(sets)}"


def flatness(curve: list[dict[str, Any]]) -> dict[str, float]:
    """Mean training targets over the last tenth of the training and over the tenth before it, as every grid
    report's "change over the last 10%" column measures it."""
    tenths = last_two_tenths(curve, "targets_explored")
    if tenths is None:
        raise ValueError("a baseline's curve needs >= 20 iterations with targets_explored to say if it flattened")
    last, before = tenths
    return {"last_tenth": last, "previous_tenth": before, "change": last - before}


def shown(path: Path) -> str:
    """``path`` as the commands and the manifest name it: from the repository's root where it lies inside it."""
    return str(path.relative_to(ROOT)) if path.is_relative_to(ROOT) else str(path)


def unseen_check(policy: Path, seed: int) -> dict[str, Any]:
    """``policy`` on the thesis_rich task's protocol (100 episodes) with evaluation seed ``seed``, by the
    ``mjswarm-eval`` command the result records (run in this process)."""
    command = f"mjswarm-eval {shown(policy)} --task {TASK} --seed {seed}"
    with tempfile.TemporaryDirectory() as tmp, contextlib.redirect_stdout(io.StringIO()):
        out = Path(tmp) / "eval.json"
        if eval_main([str(ROOT / shown(policy)), *command.split()[2:], "--json", str(out)]) != 0:
            raise RuntimeError(f"{command} failed")
        data = json.loads(out.read_text())
    summary = data["summary"]["targets_explored"]
    return {"targets_explored": round(summary["mean"], 2), "ci95": round(summary["ci95"], 2),
            "episodes": data["meta"]["episodes"], "seed": seed, "command": command}


def main(argv: list[str] | None = None) -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--grid", default="configs/ablations/baselines.yaml")
    p.add_argument("--out", default="results/baselines", help="the grid's output directory (mjswarm-ablate --out)")
    p.add_argument("--check-seed", type=int, default=None,
                   help="also evaluate every policy on the task's protocol with this evaluation seed (layouts never "
                        "used before: eval.kinematic_unseen)")
    args = p.parse_args(argv)
    grid = load_grid(ROOT / args.grid)
    out = ROOT / args.out
    store = CellStore(out)
    cells = expand(grid)
    runs = []
    for cell in (c for c in cells if c.kind == "train"):
        rec = store.read(cell.id)
        if rec is None or rec.get("status") != "ok":
            print(f"skipping {cell.id}: not finished", file=sys.stderr)
            continue
        algo, seed = cell.labels["algo"], int(cell.labels["seed"])
        source = out / Path(rec["result"]["checkpoint"]).parents[1] / "policy.pt"
        target = out / "policies" / f"{TASK}_{algo}_s{seed}.pt"
        target.parent.mkdir(parents=True, exist_ok=True)
        shutil.copyfile(source, target)
        evals = {}
        reference = {a.name: a.reference for a in grid.axes if a.stage == "eval"}
        main_evals = [c for c in cells if c.kind == "eval" and c.depends == cell.id
                      and all(c.labels.get(k) == v for k, v in reference.items())]  # the task's own protocol
        for ev in main_evals:
            erec = store.read(ev.id)
            if erec is None or erec.get("status") != "ok":
                continue
            values = [e["targets_explored"] for e in erec["result"]["episodes"]]
            mean, ci = mean_ci95(values)
            backend = ev.labels["eval_backend"]
            env = ev.config["env"]
            evals[backend] = {
                "targets_explored": round(mean, 2), "ci95": round(ci, 2), "episodes": len(values),
                "command": (f"mjswarm-eval {shown(target)} --episodes {ev.episodes} --seed {ev.eval_seed} "
                            f"--agents {env['num_agents']} --targets {env['layout']['num_targets']} "
                            f"--steps {env['max_steps']} --layout {env['layout']['mode']} --backend {backend}"),
            }
        if args.check_seed is not None:
            evals["kinematic_unseen"] = unseen_check(target, args.check_seed)
        runs.append({
            "task": TASK, "algo": algo, "seed": seed, "checkpoint": shown(target),
            "agent_samples": int(rec["result"]["samples"]), "wall_s": round(float(rec["result"]["train_wall_s"]), 1),
            "command": train_command(algo, cell.config), "eval": evals,
            "curve_flat": {k: round(v, 4) for k, v in flatness(rec["result"]["curve"]).items()},
        })
    (out / "manifest.json").write_text(json.dumps({"runs": runs}, indent=1) + "\n")
    command = (out / "command.txt").read_text().strip() if (out / "command.txt").exists() else "mjswarm-ablate"
    write_table(out / "baselines.md", runs, grid, args.grid, command)
    print(f"{len(runs)} policies -> {out / 'manifest.json'}", file=sys.stderr)


COLUMNS = {"kinematic": "targets (kinematic)", "kinematic_unseen": "targets (kinematic, unseen layouts)",
           "mujoco": "targets (mujoco)"}
"""The table's evaluation columns, by their key in a run's ``eval``; a column none of the runs has is left out."""


def write_table(path: Path, runs: list[dict[str, Any]], grid: Any, grid_file: str, command: str) -> None:
    keys = [k for k in COLUMNS if any(k in r["eval"] for r in runs)]
    unseen = next((r["eval"]["kinematic_unseen"]["command"] for r in runs if "kinematic_unseen" in r["eval"]), None)
    lines = [
        "# Baselines: default MAPPO and default IPPO on the thesis task",
        "",
        f"Written by `scripts/export_baselines.py` from the grid `{grid_file}` (`{command}`).",
        f"Evaluation: {grid.budgets.eval_episodes} deterministic episodes per policy on rich layouts of evaluation "
        f"seed {grid.budgets.eval_seed}, never used in training"
        + (f"; unseen layouts: the same protocol on an evaluation seed no study had used (`{unseen}`)" if unseen
           else "")
        + ". `flat`: mean training targets (stochastic policy) over the last tenth of the training minus the tenth "
        "before it.",
        "",
        "| algo | seed | agent-samples | train wall s | " + " | ".join(COLUMNS[k] for k in keys) + " | flat |",
        "| --- " * (5 + len(keys)) + "|",
    ]
    for r in runs:
        cols = []
        for key in keys:
            e = r["eval"].get(key)
            cols.append(f"{e['targets_explored']:.1f} ± {e['ci95']:.1f}" if e else "n/a")
        lines.append(f"| {r['algo']} | {r['seed']} | {r['agent_samples']:,} | {r['wall_s']:.0f} | "
                     + " | ".join(cols) + f" | {r['curve_flat']['change']:+.1f} |")
    lines += ["", "Mean over seeds (± 95% CI over the seed means, Student t):", "",
              "| algo | seeds | " + " | ".join(COLUMNS[k] for k in keys) + " | train wall s |",
              "| --- " * (3 + len(keys)) + "|"]
    for algo in dict.fromkeys(r["algo"] for r in runs):
        mine = [r for r in runs if r["algo"] == algo]
        cols = []
        for key in keys:
            vals = [r["eval"][key]["targets_explored"] for r in mine if key in r["eval"]]
            cols.append("{:.1f} ± {:.1f}".format(*mean_ci95(vals)) if vals else "n/a")
        wall = np.mean([r["wall_s"] for r in mine])
        lines.append(f"| {algo} | {len(mine)} | " + " | ".join(cols) + f" | {wall:.0f} |")
    lines += ["", "Training curves (mean ± std over seeds, against agent-samples and wall seconds): "
              "[training_curves.png](training_curves.png); the grid's full report: [report.md](report.md).", ""]
    path.write_text("\n".join(lines))


if __name__ == "__main__":
    main()
