"""mjswarm-eval as a subprocess on a tiny trained run."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest
from helpers import TINY_RUN

from mjswarm.config import load_config
from mjswarm.learn.trainer import train

ROOT = Path(__file__).resolve().parents[1]
TINY = [*TINY_RUN, "train.total_samples=240", "train.progress=false", "train.tensorboard=false"]


def eval_cli(args: list[str]) -> subprocess.CompletedProcess:
    script = Path(sys.executable).parent / "mjswarm-eval"
    cmd = [str(script)] if script.exists() else [sys.executable, "-m", "mjswarm.cli.eval"]
    return subprocess.run([*cmd, *args], capture_output=True, text=True, timeout=120, cwd=ROOT)


@pytest.fixture(scope="module")
def run_dir(tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("evalrun") / "run"
    train(load_config(ROOT / "configs" / "default.yaml", TINY), out)
    return out


def test_eval_other_swarm_size_json_and_trace(run_dir: Path, tmp_path: Path):
    js, png = tmp_path / "e.json", tmp_path / "t.png"
    p = eval_cli([str(run_dir), "--episodes", "3", "--agents", "5", "--targets", "25", "--steps", "15",
                  "--layout", "rich", "--seed", "4", "--json", str(js), "--trace", str(png)])
    assert p.returncode == 0, p.stderr
    assert "5 rovers, 3 episodes, 15 steps, layout rich" in p.stdout
    data = json.loads(js.read_text())
    assert len(data["records"]) == 3 and data["meta"]["agents"] == 5
    assert all(r["length"] == 15 and r["total_targets"] == 25 for r in data["records"])
    te = data["summary"]["targets_explored"]
    assert te["mean"] == pytest.approx(sum(r["targets_explored"] for r in data["records"]) / 3)
    assert te["ci95"] >= 0
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    # deterministic policy + same seed = same numbers
    from mjswarm.cli.eval import main

    assert main([str(run_dir / "checkpoints" / "final.pt"), "--episodes", "3", "--agents", "5", "--targets", "25",
                 "--steps", "15", "--layout", "rich", "--seed", "4", "--json", str(tmp_path / "e2.json")]) == 0
    assert json.loads((tmp_path / "e2.json").read_text())["records"] == data["records"]


def test_eval_bad_checkpoint(tmp_path: Path, capsys):
    from mjswarm.cli.eval import main

    bad = tmp_path / "x.pt"
    bad.write_text("nope")
    assert main([str(bad)]) == 2
    assert "corrupt" in capsys.readouterr().err
    assert main([str(tmp_path)]) == 2
    assert "holds none of" in capsys.readouterr().err
