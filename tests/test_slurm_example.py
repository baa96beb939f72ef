"""The Slurm example of docs/workers.md does what it says: SIGTERM to the batch shell reaches the training, which
writes its checkpoint and exits 143; the script requeues the job; the requeued job resumes and completes."""

from __future__ import annotations

import os
import re
import signal
import subprocess
import time
from pathlib import Path

from helpers import TINY_RUN

ROOT = Path(__file__).resolve().parents[1]


def slurm_script() -> str:
    page = (ROOT / "docs" / "workers.md").read_text()
    block = re.search(r"On a Slurm cluster.*?```bash\n(.*?)```", page, re.S)
    assert block, "the Slurm example of docs/workers.md is gone"
    return block.group(1)


def test_readme_slurm_example_requeues_on_sigterm_and_resumes(tmp_path):
    script = slurm_script().replace("configs/mujoco/slide.yaml", "configs/default.yaml")
    (tmp_path / "job.sh").write_text(script)
    for name in (".venv", "configs"):
        (tmp_path / name).symlink_to(ROOT / name)
    bin_dir = tmp_path / "bin"
    bin_dir.mkdir()
    (bin_dir / "scontrol").write_text(f'#!/bin/sh\necho "$@" >> {tmp_path}/scontrol.log\n')
    (bin_dir / "scontrol").chmod(0o755)
    env = {**os.environ, "PATH": f"{bin_dir}:{os.environ['PATH']}", "SLURM_JOB_NAME": "demo", "SLURM_JOB_ID": "42",
           "SLURM_CPUS_PER_TASK": "1", "OMP_NUM_THREADS": "1"}
    sets = [*TINY_RUN, "train.total_samples=600000", "train.checkpoint_every=1000", "train.progress=false",
            "train.tensorboard=false", "train.final_eval_episodes=0", "train.torch_threads=1"]
    job = subprocess.Popen(["bash", "job.sh", "--set", *sets], cwd=tmp_path, env=env, stdout=subprocess.PIPE,
                           stderr=subprocess.PIPE, text=True)
    metrics = tmp_path / "runs" / "demo" / "metrics.csv"
    deadline = time.monotonic() + 120
    while not (metrics.is_file() and len(metrics.read_text().splitlines()) > 3):
        assert job.poll() is None and time.monotonic() < deadline, job.communicate()
        time.sleep(0.05)
    job.send_signal(signal.SIGTERM)  # what --signal=B:TERM does: the batch shell only
    _, err = job.communicate(timeout=120)
    assert job.returncode == 143, err
    assert "SIGTERM: stopped after iteration" in err, err
    assert (tmp_path / "scontrol.log").read_text().split() == ["requeue", "42"]
    assert (tmp_path / "runs" / "demo" / "checkpoints" / "last.pt").is_file()
    # the requeued job (same arguments, a smaller budget here so that it ends) finds the run and resumes it
    sets[sets.index("train.total_samples=600000")] = "train.total_samples=1200"
    again = subprocess.run(["bash", "job.sh", "--set", *sets], cwd=tmp_path, env=env, capture_output=True, text=True,
                           timeout=300)
    assert again.returncode == 0, again.stderr
    assert "done: 10 iterations, 1200 agent-samples" in again.stderr, again.stderr
    assert (tmp_path / "scontrol.log").read_text().split() == ["requeue", "42"]  # no second requeue
