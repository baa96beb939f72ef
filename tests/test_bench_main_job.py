"""scripts/bench_main_job.py on a tiny budget: the README's main job runs, its numbers come back as JSON."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


@pytest.mark.slow
def test_the_main_job_benchmark_times_and_scores_the_readme_run() -> None:
    out = subprocess.run(
        [sys.executable, "scripts/bench_main_job.py", "--set", "train.total_samples=9600",
         "train.final_eval_episodes=1"],
        cwd=ROOT, check=True, capture_output=True, text=True,
    ).stdout
    result = json.loads(out)
    assert result["iterations"] == 2 and result["agent_samples"] >= 9600
    assert 0 < result["train_wall_s"] < result["job_wall_s"]
    task = result["task_protocol"]
    assert task["task"] == "thesis_rich" and 0 <= task["targets_explored"] <= 140 and task["ci95"] >= 0
    assert 0 <= result["final_eval"]["targets_explored"]["mean"] <= 140
