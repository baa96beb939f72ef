"""What a training run reports per iteration: a metrics.csv row, TensorBoard scalars, the progress bar."""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np

from mjswarm.config import Config
from mjswarm.learn.metrics import append_row, metric_columns
from mjswarm.scenarios import scenario_type

BAR_STATS = (("approx_kl", "kl", ".4f"), ("explained_variance", "ev", ".2f"))
"""Update statistics the progress bar shows when the learner reports them: (key, label, format)."""


class RunLog:
    """The per-iteration outputs of one run in ``run_dir`` (metrics.csv already holds the kept rows)."""

    def __init__(self, cfg: Config, run_dir: Path, counters: dict[str, Any], resume: bool,
                 update_stats: tuple[str, ...]) -> None:
        self.cfg = cfg
        self.scenario = scenario_type(cfg.env.scenario)
        self.update_stats = update_stats
        self.columns = metric_columns(cfg.env.scenario, update_stats)
        self.path = run_dir / "metrics.csv"
        self.tb = None
        if cfg.train.tensorboard:
            from torch.utils.tensorboard import SummaryWriter

            self.tb = SummaryWriter(str(run_dir / "tb"), purge_step=counters["iteration"] + 1 if resume else None)
        self.shown: dict[str, str] = {}
        """The progress bar's episode values: those of the last iteration in which episodes finished."""
        self.bar = None
        if cfg.train.progress:
            from tqdm import tqdm

            total = cfg.train.total_samples
            self.bar = tqdm(total=total, initial=min(counters["samples"], total), unit="sample", unit_scale=True,
                            dynamic_ncols=True, desc=run_dir.name)

    def iteration(self, counters: dict[str, Any], episodes: list[dict], stats: dict[str, float], samples: int,
                  dt: float, worker_restarts: int = 0) -> dict[str, Any]:
        """Report one finished iteration (``counters`` already advanced; ``worker_restarts``: dead rollout workers
        replaced while collecting it); returns its metrics.csv row."""
        primary = self.scenario.primary

        def ep_mean(key: str) -> float:
            return float(np.mean([e[key] for e in episodes])) if episodes else float("nan")

        row = {
            "iteration": counters["iteration"], "samples": counters["samples"], "env_steps": counters["env_steps"],
            "episodes": counters["episodes"], "return": ep_mean("return"), primary: ep_mean(primary),
            "agent_collisions": ep_mean("agent_collisions"), "obstacle_collisions": ep_mean("obstacle_collisions"),
            "episode_length": ep_mean("length"), "physics_resets": ep_mean("physics_resets"),
            "worker_restarts": worker_restarts, **{k: stats[k] for k in self.update_stats},
            "samples_per_s": samples / dt, "iter_s": dt, "wall_s": counters["wall_s"],
        }
        append_row(self.path, row, self.columns)
        if self.tb is not None and counters["iteration"] % self.cfg.train.log_every == 0:
            for k, v in row.items():
                if k != "iteration" and isinstance(v, float) and math.isfinite(v):
                    self.tb.add_scalar(f"train/{k}", v, counters["iteration"])
            self.tb.flush()
        if episodes:  # the bar shows the latest finished episodes, not the NaN of an iteration without any
            self.shown = {self.scenario.short: f"{row[primary]:.1f}", "ret": f"{row['return']:.1f}"}
        if self.bar is not None:
            self.bar.update(min(samples, self.bar.total - self.bar.n))
            shown = {short: f"{stats[key]:{spec}}" for key, short, spec in BAR_STATS if key in stats}
            self.bar.set_postfix(it=counters["iteration"], **self.shown, **shown, sps=f"{row['samples_per_s']:.0f}")
        return row

    def close(self) -> None:
        if self.bar is not None:
            self.bar.close()
        if self.tb is not None:
            self.tb.close()
