"""mjswarm-ablate end to end on tiny budgets: both backends, local pool and Ray, resume, a failing cell."""

from __future__ import annotations

import csv
import json
import sys
from pathlib import Path

import matplotlib.image as mpimg
import pytest
import yaml

from mjswarm.cli.ablate import main

TINY = {
    "env.num_envs": 2,
    "env.num_agents": 3,
    "env.max_steps": 12,
    "env.layout.map_size": [40.0, 40.0],
    "env.layout.num_targets": 30,
    "env.layout.num_obstacles": 3,
    "env.layout.spawn_radius": 5.0,
    "env.layout.center_obstacle_radius": 10.0,
    "env.layout.num_center_obstacles": 1,
    "env.grid_cells": [40, 40],
    "env.occupancy_grid": False,
    "algo.name": "ippo",
    "algo.batch_size": 72,
    "algo.minibatches": 1,
    "train.device": "cpu",
    "train.checkpoint_every": 1,
}


def write_grid(tmp: Path, name: str, train_backends: list[str], broken: bool) -> Path:
    """A tiny grid; with ``broken`` a kinematic training reads a corrupt layout file and fails inside its cell."""
    setup: dict = {"ok": {}}
    if broken:
        bad = tmp / "corrupt_layout.json"
        bad.write_text("{ this is not json")
        setup["broken"] = {"env.layout.mode": "fixed", "env.layout.file": str(bad)}
    grid = {
        "name": name,
        "description": "tiny test grid",
        "overrides": TINY,
        "train_backends": train_backends,
        "eval_backends": ["kinematic", "mujoco"],
        "seeds": [0],
        "axes": [
            {"name": "setup", "stage": "train", "backends": ["kinematic"], "values": setup},
            {"name": "knob", "stage": "eval", "backends": ["mujoco"],
             "values": {"default": {}, "latency2": {"env.action_latency": 2}}},
            {"name": "agents", "stage": "eval", "values": {"n2": {"env.num_agents": 2}, "n4": {"env.num_agents": 4}}},
        ],
        "eval_overrides": {"env.max_steps": 10},
        "budgets": {"train_samples": 144, "eval_episodes": 2, "eval_num_envs": 2},
        "report": {"knob_axis": "knob", "scalability_axis": "agents"},
    }
    path = tmp / f"{name}.yaml"
    path.write_text(yaml.safe_dump(grid, sort_keys=False))
    return path


def run_cli(monkeypatch: pytest.MonkeyPatch, *args: str) -> int:
    monkeypatch.setattr(sys, "argv", ["mjswarm-ablate", *map(str, args)])
    return main()


def read_rows(out: Path) -> list[dict[str, str]]:
    with open(out / "results.csv", newline="") as f:
        return list(csv.DictReader(f))


def check_outputs(out: Path, expect_failed: bool) -> list[dict[str, str]]:
    rows = read_rows(out)
    assert rows, "results.csv is empty"
    report = (out / "report.md").read_text()
    for section in ("## Status", "## Evaluations", "## Trainings", "## Transfer matrix", "## Scalability",
                    "## Which knobs explain the gap", "mjswarm-ablate "):
        assert section in report, section
    for png in ("targets.png", "transfer.png", "training_curves.png", "scalability_targets_explored.png",
                "scalability_agent_collisions.png", "scalability_obstacle_collisions.png"):
        image = mpimg.imread(out / png)
        assert image.ndim == 3 and image.shape[0] > 100, png
    for path in (out / "cells").glob("*.json"):
        json.loads(path.read_text())  # strict JSON, no NaN
    ok = [r for r in rows if r["status"] == "ok"]
    for r in ok:
        if r["kind"] == "eval":
            assert int(r["episodes"]) == 2
            assert 0 <= float(r["targets_explored"]) <= float(r["reachable_targets"])
        assert (out / "cells" / f"{r['cell']}.json").is_file()
    backends = {(r["train_backend"], r["eval_backend"]) for r in ok if r["kind"] == "eval"}
    assert ("kinematic", "mujoco") in backends and ("kinematic", "kinematic") in backends
    failed = [r for r in rows if r["status"] == "failed"]
    if expect_failed:
        assert [r["cell"] for r in failed] == ["train.kinematic.setup=broken.s0"]
        assert "JSON" in failed[0]["error"] or "Expecting" in failed[0]["error"]
        record = json.loads((out / "cells" / "train.kinematic.setup=broken.s0.json").read_text())
        assert "Traceback" in record["traceback"]
        blocked = [r for r in rows if r["status"] == "blocked"]
        assert blocked and all(r["train_cell"] == "train.kinematic.setup=broken.s0" for r in blocked)
        assert "train.kinematic.setup=broken.s0" in report and "failed" in report
    else:
        assert not failed, [(r["cell"], r["error"]) for r in failed]
    return rows


@pytest.fixture(scope="module")
def local_run(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, Path, int]:
    tmp = tmp_path_factory.mktemp("ablate")
    grid = write_grid(tmp, "tiny", ["kinematic", "mujoco"], broken=True)
    out = tmp / "out"
    mp = pytest.MonkeyPatch()
    try:
        code = run_cli(mp, grid, "--out", out, "--workers", 2)
    finally:
        mp.undo()
    return grid, out, code


def test_local_pool_both_backends_with_a_failing_cell(local_run: tuple[Path, Path, int]) -> None:
    _, out, code = local_run
    assert code == 1  # one training failed: reported, the rest finished
    rows = check_outputs(out, expect_failed=True)
    trained = {r["train_backend"] for r in rows if r["kind"] == "train" and r["status"] == "ok"}
    assert trained == {"kinematic", "mujoco"}
    assert sum(r["status"] == "ok" for r in rows) == 2 + 2 * 6  # 2 trainings, 6 evaluations each


def test_resume_skips_finished_cells(local_run: tuple[Path, Path, int], monkeypatch: pytest.MonkeyPatch,
                                     capsys: pytest.CaptureFixture[str]) -> None:
    grid, out, _ = local_run
    ok_before = {p.name: p.read_text() for p in (out / "cells").glob("*.json")
                 if json.loads(p.read_text())["status"] == "ok"}
    dropped = "train.mujoco.setup=ok.s0.on-mujoco.knob=latency2.agents=n4"
    assert f"{dropped}.json" in ok_before
    (out / "cells" / f"{dropped}.json").unlink()
    capsys.readouterr()
    assert run_cli(monkeypatch, grid, "--out", out, "--workers", 2, "--resume") == 1
    log = capsys.readouterr().err
    # only the failed training, its blocked evaluations and the dropped cell run again
    assert f"{len(ok_before) - 1} finished before or reused, 8 to run" in log, log
    assert f"ok      {dropped}" in log
    after = {p.name: p.read_text() for p in (out / "cells").glob("*.json")}
    for name, text in ok_before.items():
        if name != f"{dropped}.json":
            assert after[name] == text, f"{name} was rerun"
    check_outputs(out, expect_failed=True)
    # --report-only rewrites the report from the records and keeps the command that ran the cells
    assert run_cli(monkeypatch, grid, "--out", out, "--report-only") == 1
    report = (out / "report.md").read_text()
    assert "--workers 2 --resume\n# report rewritten from OUT/cells with:" in report
    assert after == {p.name: p.read_text() for p in (out / "cells").glob("*.json")}


def test_reuse_takes_another_grids_trainings(local_run: tuple[Path, Path, int], tmp_path: Path,
                                            monkeypatch: pytest.MonkeyPatch,
                                            capsys: pytest.CaptureFixture[str]) -> None:
    """A grid whose training has the same resolved config as a finished one elsewhere evaluates that policy
    instead of training again (the scalability grid evaluates the thesis grid's policies this way)."""
    _, source, _ = local_run
    spec = {
        "name": "reuser", "overrides": TINY, "train_backends": ["kinematic"], "eval_backends": ["kinematic"],
        "seeds": [0],
        "axes": [{"name": "family", "stage": "train", "values": {"same_config": {}}},
                 {"name": "agents", "stage": "eval", "values": {"n5": {"env.num_agents": 5}}}],
        "budgets": {"train_samples": 144, "eval_episodes": 2, "eval_num_envs": 2},
    }
    grid = tmp_path / "reuser.yaml"
    grid.write_text(yaml.safe_dump(spec, sort_keys=False))
    out = tmp_path / "out"
    capsys.readouterr()
    assert run_cli(monkeypatch, grid, "--out", out, "--reuse", source) == 0
    log = capsys.readouterr().err
    assert "1 finished before or reused, 1 to run" in log, log
    train = json.loads((out / "cells" / "train.kinematic.family=same_config.s0.json").read_text())
    assert train["reused_from"] == str(source / "cells" / "train.kinematic.setup=ok.s0.json")
    assert (out / train["result"]["checkpoint"]).resolve() == (
        source / "runs" / "train.kinematic.setup=ok.s0" / "checkpoints" / "final.pt").resolve()
    assert not (out / "runs").exists() or not list((out / "runs").iterdir())  # nothing was trained here
    (ev,) = [r for r in read_rows(out) if r["kind"] == "eval"]
    assert ev["status"] == "ok" and int(ev["episodes"]) == 2
    # a changed config is not the same training: it would run again
    spec["overrides"] = {**TINY, "algo.epochs": 2}
    grid.write_text(yaml.safe_dump(spec, sort_keys=False))
    assert run_cli(monkeypatch, grid, "--out", tmp_path / "out2", "--reuse", source, "--dry-run") == 0
    from mjswarm.ablate.cells import expand
    from mjswarm.ablate.grid import load_grid
    from mjswarm.ablate.runner import reused_cells

    assert reused_cells(expand(load_grid(grid)), str(tmp_path / "out2"), (str(source),)) == []
    with pytest.raises(ValueError, match="not a grid's output directory"):
        reused_cells([], str(out), (str(tmp_path),))


def test_reuse_takes_committed_records_without_checkpoints(local_run: tuple[Path, Path, int], tmp_path: Path,
                                                           monkeypatch: pytest.MonkeyPatch,
                                                           capsys: pytest.CaptureFixture[str]) -> None:
    """A grid committed as records only (runs/ is not in git) still gives its evaluations and trainings to a grid
    with the same cells; a training is retrained only where a cell still to run needs its checkpoint."""
    import shutil

    from mjswarm.ablate.cells import expand
    from mjswarm.ablate.grid import load_grid
    from mjswarm.ablate.runner import drop_missing_checkpoints, reused_cells

    grid, source, _ = local_run
    committed = tmp_path / "committed"
    shutil.copytree(source / "cells", committed / "cells")  # records, no checkpoints
    cells = [c for c in expand(load_grid(grid)) if ".setup=ok." in c.id]
    out = str(tmp_path / "out")
    reused = {r["id"]: r for r in reused_cells(cells, out, (str(committed),))}
    assert sorted(reused) == sorted(c.id for c in cells)
    assert drop_missing_checkpoints(cells, reused, out) == []  # nothing left to run needs a checkpoint
    for cell in cells:
        original = json.loads((committed / "cells" / f"{cell.id}.json").read_text())
        assert reused[cell.id]["digest"] == cell.digest and reused[cell.id]["reused_from"].endswith(f"{cell.id}.json")
        if cell.kind == "eval":
            assert reused[cell.id]["result"] == original["result"]
    # one evaluation missing: the checkpoint-less training it needs runs again, the other evaluations are reused
    missing = next(c for c in cells if c.kind == "eval" and c.labels["train_backend"] == "kinematic")
    (committed / "cells" / f"{missing.id}.json").unlink()
    reused = {r["id"]: r for r in reused_cells(cells, out, (str(committed),))}
    assert missing.id not in reused and drop_missing_checkpoints(cells, reused, out) == [missing.depends]
    capsys.readouterr()
    assert run_cli(monkeypatch, grid, "--out", tmp_path / "out", "--reuse", committed, "--dry-run") == 0


def test_resume_keeps_records_of_cells_renamed_by_a_new_axis(local_run: tuple[Path, Path, int], tmp_path: Path,
                                                              monkeypatch: pytest.MonkeyPatch,
                                                              capsys: pytest.CaptureFixture[str]) -> None:
    """An eval axis added at its reference value renames every evaluation but changes no digest: --resume finds
    their records by digest in OUT and runs nothing that had finished."""
    import shutil

    grid, source, _ = local_run
    out = tmp_path / "out"
    shutil.copytree(source, out)
    spec = yaml.safe_load(grid.read_text())
    spec["axes"].append({"name": "fault", "stage": "eval", "values": {"none": {}}})
    renamed = tmp_path / "renamed.yaml"
    renamed.write_text(yaml.safe_dump(spec, sort_keys=False))
    ok = [r for r in read_rows(source) if r["status"] == "ok"]
    capsys.readouterr()
    run_cli(monkeypatch, renamed, "--out", out, "--resume", "--workers", 1)
    log = capsys.readouterr().err
    assert f"{len(ok)} finished before or reused" in log, log
    rows = read_rows(out)
    assert all(r["cell"].endswith(".fault=none") for r in rows if r["kind"] == "eval")
    assert sum(r["status"] == "ok" for r in rows) == len(ok)


def test_refuses_to_overwrite_without_resume(local_run: tuple[Path, Path, int],
                                             monkeypatch: pytest.MonkeyPatch) -> None:
    grid, out, _ = local_run
    assert run_cli(monkeypatch, grid, "--out", out) == 2


@pytest.mark.slow  # ~30 s on an idle 2-core machine (Ray start-up and worker imports); CI runs slow tests
def test_ray_local_instance(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    pytest.importorskip("ray")
    grid = write_grid(tmp_path, "tiny_ray", ["kinematic"], broken=False)
    out = tmp_path / "out"
    code = run_cli(monkeypatch, grid, "--out", out, "--ray", "local", "--workers", 2)
    rows = check_outputs(out, expect_failed=False)
    assert code == 0
    assert sum(r["status"] == "ok" for r in rows) == 1 + 6


def test_killing_the_driver_takes_its_workers_with_it(tmp_path: Path) -> None:
    """A SIGKILLed mjswarm-ablate leaves no orphan worker training on into the grid's run directories."""
    import os
    import signal
    import subprocess
    import time

    grid = tmp_path / "g.yaml"
    overrides = {**TINY, "algo.batch_size": 72}
    grid.write_text(yaml.safe_dump({"name": "orphans", "overrides": overrides, "train_backends": ["kinematic"],
                                    "eval_backends": ["kinematic"], "seeds": [0, 1],
                                    "budgets": {"train_samples": 10_000_000, "eval_episodes": 1}}))
    driver = subprocess.Popen([sys.executable, "-m", "mjswarm.cli.ablate", str(grid), "--workers", "2",
                               "--out", str(tmp_path / "out")], stderr=subprocess.DEVNULL)

    def workers() -> list[int]:
        out = subprocess.run(["ps", "-eo", "pid=,ppid="], capture_output=True, text=True).stdout.split()
        pairs = list(zip(map(int, out[::2]), map(int, out[1::2]), strict=True))
        return [pid for pid, ppid in pairs if ppid == driver.pid]

    deadline = time.time() + 60
    while time.time() < deadline and not list((tmp_path / "out").glob("runs/*/metrics.csv")):
        time.sleep(0.5)  # the workers are training
    kids = workers()
    assert kids, "no worker started"
    os.kill(driver.pid, signal.SIGKILL)
    driver.wait()
    deadline = time.time() + 20
    alive = kids
    while alive and time.time() < deadline:
        time.sleep(0.5)
        alive = [k for k in kids if os.path.exists(f"/proc/{k}") and "zombie" not in _state(k)]
    for k in alive:  # do not leave them training when the assertion fails
        os.kill(k, signal.SIGKILL)
    assert not alive, f"workers {alive} outlived their driver"


def _state(pid: int) -> str:
    try:
        return open(f"/proc/{pid}/status").read().split("State:")[1].split("\n")[0].lower()
    except (OSError, IndexError):
        return "zombie"


def test_fidelity_ladder_matrix(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """Rungs as axis values that set env.backend: cells are labelled with the backend that runs, the slide rung
    fine-tunes the kinematic policy (init_from), and the report gets the rung x rung matrix, the transfer gaps
    and the ranked steps up the ladder."""
    rungs = {"kinematic": {"env.backend": "kinematic"}, "slide": {"env.backend": "mujoco"}}
    spec = {
        "name": "ladder", "overrides": TINY, "train_backends": ["kinematic"], "eval_backends": ["kinematic"],
        "seeds": [0],
        "axes": [{"name": "trained", "stage": "train", "values": rungs, "init_from": {"slide": "kinematic"}},
                 {"name": "on", "stage": "eval", "values": rungs}],
        "budgets": {"train_samples": 144, "eval_episodes": 2, "eval_num_envs": 2},
        "report": {"matrix": {"rows": "trained", "cols": "on", "compare": [["slide", "kinematic"]]}},
    }
    grid = tmp_path / "ladder.yaml"
    grid.write_text(yaml.safe_dump(spec, sort_keys=False))
    out = tmp_path / "out"
    assert run_cli(monkeypatch, grid, "--out", out, "--workers", 2) == 0
    rows = {r["cell"]: r for r in read_rows(out)}
    assert "train.mujoco.trained=slide.s0" in rows and "train.kinematic.trained=kinematic.s0" in rows
    assert rows["train.mujoco.trained=slide.s0.on-kinematic.on=kinematic"]["eval_backend"] == "kinematic"
    # the fine-tuning ran after the training it starts from, from that training's final checkpoint
    tuned = json.loads((out / "cells" / "train.mujoco.trained=slide.s0.json").read_text())
    assert tuned["depends"] == "train.kinematic.trained=kinematic.s0"
    run_cfg = yaml.safe_load((out / "runs" / "train.mujoco.trained=slide.s0" / "config.yaml").read_text())
    parent = out / "runs" / "train.kinematic.trained=kinematic.s0"
    assert Path(run_cfg["train"]["init_from"]) == parent / "checkpoints" / "final.pt"
    report = (out / "report.md").read_text()
    ladder = report.split("## The fidelity ladder", 1)[1].split("\n## ", 1)[0]
    assert "trained on kinematic, fine-tuned on slide" in ladder and "on kinematic" in ladder
    assert "kinematic -> slide" in ladder and "What fine-tuning on a rung wins back" in ladder
    assert "Transfer gap" in ladder and "n/a" not in ladder.split("Transfer gap")[0]
    compared = ladder.split("Policy against policy", 1)[1].split("\n\n", 2)[1]
    line = next(r for r in compared.splitlines() if r.startswith("| trained on kinematic, fine-tuned on slide - "))
    minutes = [float(m) for m in line.rstrip(" |").rsplit("|", 1)[1].split("/")]
    walls = {k: json.loads((out / "cells" / f"train.{b}.trained={k}.s0.json").read_text())["result"]["train_wall_s"]
             / 60 for k, b in (("kinematic", "kinematic"), ("slide", "mujoco"))}
    assert minutes == pytest.approx([walls["slide"] + walls["kinematic"], walls["kinematic"]], abs=0.06)
    # a training resumed across sessions: its cell's wall_s is the last session's, the column its whole training's
    first = out / "cells" / "train.kinematic.trained=kinematic.s0.json"
    record = json.loads(first.read_text())
    record["wall_s"], record["result"]["train_wall_s"] = 0.6, 600.0
    first.write_text(json.dumps(record))
    assert run_cli(monkeypatch, grid, "--out", out, "--report-only") == 0
    ladder = (out / "report.md").read_text().split("## The fidelity ladder", 1)[1]
    line = next(r for r in ladder.splitlines() if r.startswith("| trained on kinematic, fine-tuned on slide - "))
    assert [float(m) for m in line.rstrip(" |").rsplit("|", 1)[1].split("/")] == pytest.approx(
        [walls["slide"] + 10.0, 10.0], abs=0.06)
    assert mpimg.imread(out / "ladder.png").shape[0] > 100
    # the same rung twice through the backends list is refused before any work
    spec["train_backends"] = ["kinematic", "mujoco"]
    grid.write_text(yaml.safe_dump(spec, sort_keys=False))
    assert run_cli(monkeypatch, grid, "--out", tmp_path / "dup", "--dry-run") == 2


def test_evaluations_run_as_soon_as_their_training_finishes(tmp_path: Path, monkeypatch: pytest.MonkeyPatch,
                                                           capsys: pytest.CaptureFixture[str]) -> None:
    """One worker, three trainings: each training's evaluations run before the next training starts."""
    spec = {"name": "order", "overrides": TINY, "train_backends": ["kinematic"], "eval_backends": ["kinematic"],
            "seeds": [0, 1, 2], "budgets": {"train_samples": 72, "eval_episodes": 1, "eval_num_envs": 1}}
    grid = tmp_path / "order.yaml"
    grid.write_text(yaml.safe_dump(spec, sort_keys=False))
    capsys.readouterr()
    assert run_cli(monkeypatch, grid, "--out", tmp_path / "out", "--workers", 1) == 0
    done = [line.split()[2] for line in capsys.readouterr().err.splitlines() if line.startswith("[")]
    assert done == ["train.kinematic.s0", "train.kinematic.s0.on-kinematic", "train.kinematic.s1",
                    "train.kinematic.s1.on-kinematic", "train.kinematic.s2", "train.kinematic.s2.on-kinematic"], done
