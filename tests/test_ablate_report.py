"""The report's analyses on synthetic records with known answers."""

from __future__ import annotations

import csv
from pathlib import Path

import pytest
import yaml
from helpers import two_axis_grid

from mjswarm.ablate.cells import expand
from mjswarm.ablate.grid import load_grid
from mjswarm.ablate.report import write_report
from mjswarm.typedconfig import ConfigError

GRID = {
    **two_axis_grid("synthetic", {"default": {}, "close": {"env.mujoco.kp": 9000.0}, "far": {"env.mujoco.kp": 100.0}}),
    "exclude": [{"reward": "global", "train_backend": "mujoco"}],
    "budgets": {"eval_episodes": 3},
    "report": {"knob_axis": "knob",
               "thesis": [{"match": {"reward": "local", "train_backend": "kinematic"}, "label": "local",
                           "targets": 99}],
               "thesis_eval": {"eval_backend": "kinematic"}},
}


def targets(labels: dict[str, str]) -> float:
    """Known truth: 50 on the training backend; mujoco from kinematic loses 20 (close: 5, far: 40)."""
    same = labels["train_backend"] == labels["eval_backend"]
    knob = labels.get("knob", "default")
    if labels["train_backend"] == "kinematic" and not same:
        return 50.0 - {"default": 20.0, "close": 5.0, "far": 40.0}[knob]
    return 50.0 + (1.0 if labels["reward"] == "global" else 0.0)


def fake_records(cells) -> dict:
    records = {}
    for c in cells:
        rec = {"id": c.id, "kind": c.kind, "labels": c.labels, "digest": c.digest, "status": "ok", "wall_s": 1.0}
        if c.kind == "train":
            rec["result"] = {"checkpoint": "x", "samples": 4800, "final": {"return": 10.0, "targets_explored": 5.0},
                             "curve": [{"iteration": "1", "samples": "4800", "return": "10", "targets_explored": "5"}]}
        else:
            t = targets(c.labels)
            eps = [{"targets_explored": t + d, "agent_collisions": 1.0, "obstacle_collisions": 2.0, "return": t,
                    "length": 100.0, "reachable_targets": 140.0} for d in (-1.0, 0.0, 1.0)]
            rec["result"] = {"episodes": eps}
        records[c.id] = rec
    failing = next(c for c in cells if c.kind == "eval" and c.labels["knob"] == "far")
    records[failing.id] = {**records[failing.id], "status": "failed", "error": "RuntimeError: boom | here"}
    return records


def test_report_numbers_follow_the_records(tmp_path: Path) -> None:
    path = tmp_path / "grid.yaml"
    path.write_text(yaml.safe_dump(GRID, sort_keys=False))
    grid = load_grid(path)
    cells = expand(grid)
    records = fake_records(cells)
    report = write_report(grid, str(path), cells, records, tmp_path / "out", "mjswarm-ablate grid.yaml").read_text()
    with open(tmp_path / "out" / "results.csv", newline="") as f:
        rows = list(csv.DictReader(f))
    assert len(rows) == len(cells)
    assert sum(r["status"] == "failed" for r in rows) == 1
    same = next(r for r in rows if r["kind"] == "eval" and r["train_backend"] == r["eval_backend"] == "kinematic"
                and r["reward"] == "local")
    assert float(same["targets_explored"]) == 50.0
    # transfer gap kinematic -> mujoco at the reference knob: -20, exactly (no spread in the gap)
    assert "| kinematic -> mujoco | -20.0 [" in report
    # knob ranking: close shrinks |gap| by 15 and ranks first; far widens it by 20 and ranks last
    ranking = report.split("## Which knobs explain the gap")[1].split("##")[0]
    lines = [ln for ln in ranking.splitlines() if ln.startswith("| reward=")]
    assert "close" in lines[0] and "+15.0" in lines[0]
    assert "far" in lines[-1] and "-20.0" in lines[-1]
    # thesis table: our kinematic-trained local policies on the kinematic backend, beside the thesis's 99
    thesis = report.split("## Beside the thesis")[1].split("##")[0]
    assert "| local | kinematic | 99 | 50.0 [" in thesis
    assert "boom / here" in report  # failures are listed, pipes escaped
    for name in ("targets.png", "transfer.png", "training_curves.png"):
        assert (tmp_path / "out" / name).stat().st_size > 1000


def test_learner_table_against_the_reference(tmp_path: Path) -> None:
    """Two learner arms with known curves and evaluations: the table reports the gap, the training
    targets along the budget, the rate and when the threshold was reached."""
    grid_data = {
        "name": "learner", "train_backends": ["kinematic"], "eval_backends": ["kinematic"], "seeds": [0, 1],
        "overrides": {"algo.name": "ippo", "env.occupancy_grid": False},
        "axes": [{"name": "arm", "stage": "train",
                  "values": {"ref": {}, "fast": {"algo.epochs": 3}}}],
        "budgets": {"train_samples": 1000, "eval_episodes": 3},
        "report": {"learner_axis": "arm", "learner_threshold": 40},
    }
    path = tmp_path / "grid.yaml"
    path.write_text(yaml.safe_dump(grid_data, sort_keys=False))
    grid = load_grid(path)
    cells = expand(grid)
    records = {}
    for c in cells:
        fast = c.labels["arm"] == "fast"
        rec = {"id": c.id, "kind": c.kind, "labels": c.labels, "digest": c.digest, "status": "ok", "wall_s": 1.0}
        if c.kind == "train":  # targets rise 10 per 100 samples (fast: 20), one second per 100 samples
            curve = [{"iteration": str(i), "samples": str(100 * i), "return": "0", "wall_s": str(float(i)),
                      "targets_explored": str((20 if fast else 10) * i)} for i in range(1, 11)]
            rec["result"] = {"samples": 1000, "train_wall_s": 10.0, "curve": curve, "final": {}}
        else:
            t = 60.0 if fast else 50.0
            rec["result"] = {"episodes": [{"targets_explored": t + d, "agent_collisions": 0.0,
                                           "obstacle_collisions": 0.0, "return": t, "length": 100.0,
                                           "reachable_targets": 140.0} for d in (-1.0, 0.0, 1.0)]}
        records[c.id] = rec
    report = write_report(grid, str(path), cells, records, tmp_path / "out", "mjswarm-ablate grid.yaml").read_text()
    lines = report.splitlines()
    rows = {line.split(" | ")[0].strip("| "): line for line in lines if line.startswith(("| ref", "| fast"))}
    # trailing 10-iteration means of 10 i: 17.5 at 250 samples (between 15 and 20), 30 at 500, 55 at 1000;
    # they reach 40 at i = 7 (mean of 10..70): 700 samples, 7 s. Twice as fast: 40 at i = 3. Rate: 100 / s.
    assert rows["ref"] == "| ref | 2/2 | 50.0 [49.3, 50.7] | reference | 17.5 / 30.0 / 55.0 | 100 | 700 | 7 |"
    assert rows["fast"].startswith("| fast | 2/2 | 60.0 [59.3, 60.7] | 10.0 [")  # fast - ref = +10
    assert rows["fast"].endswith("| 35.0 / 60.0 / 110.0 | 100 | 300 | 3 |")
    with pytest.raises(ConfigError, match=r"report\.learner_axis"):
        bad = {**grid_data, "report": {"learner_axis": "nope"}}
        path.write_text(yaml.safe_dump(bad, sort_keys=False))
        load_grid(path)


def test_training_table_says_whether_the_curves_flattened(tmp_path: Path) -> None:
    """The change over the last tenth is last-tenth mean minus the tenth before, per seed, then over seeds."""
    from mjswarm.ablate.analyses import last_tenth_change

    rising = [{"targets_explored": str(float(i))} for i in range(40)]  # +4 per tenth (4 iterations a tenth)
    flat = [{"targets_explored": "7"}] * 40
    assert last_tenth_change(rising, "targets_explored") == pytest.approx(4.0)
    assert last_tenth_change(flat, "targets_explored") == pytest.approx(0.0)
    assert last_tenth_change(rising[:19], "targets_explored") is None  # too short to say

    path = tmp_path / "grid.yaml"
    path.write_text(yaml.safe_dump(GRID, sort_keys=False))
    grid = load_grid(path)
    cells = expand(grid)
    records = fake_records(cells)
    trainings = [c for c in cells if c.kind == "train" and c.labels["train_backend"] == "kinematic"
                 and c.labels["reward"] == "local"]
    assert len(trainings) == 2  # seeds 0 and 1
    for c, curve in zip(trainings, (rising, flat), strict=True):
        records[c.id]["result"]["curve"] = curve
    from mjswarm.ablate.analyses import training_table

    table = training_table(grid, cells, records)
    row = next(line for line in table.splitlines() if line.startswith("| kinematic | local"))
    assert "| +2.0 (+0.0 to +4.0) |" in row
    # wall time a seed: the training's own, summed over the sessions a resumed one ran in, not its last session's
    for c, wall in zip(trainings, (300.0, 500.0), strict=True):
        records[c.id]["result"]["train_wall_s"] = wall
    table = training_table(grid, cells, records)
    assert next(line for line in table.splitlines() if line.startswith("| kinematic | local")).endswith("| 400 |")
    # the synthetic records' one-iteration curves are too short to say
    assert "| n/a |" in next(line for line in table.splitlines() if line.startswith("| mujoco | local"))


def test_a_fine_tunings_curve_continues_its_parents(tmp_path: Path) -> None:
    """A fine-tuning (init_from) is plotted from where its parent's curve ended, in samples and wall seconds."""
    from mjswarm.ablate.plots import continued_curve, lineage_offset

    data = {**GRID, "report": {}}
    data["axes"] = [{**GRID["axes"][0], "init_from": {"global": "local"}}, GRID["axes"][1]]
    path = tmp_path / "grid.yaml"
    path.write_text(yaml.safe_dump(data, sort_keys=False))
    cells = expand(load_grid(path))
    records = fake_records(cells)
    by_id = {c.id: c for c in cells}
    child = by_id["train.kinematic.reward=global.s1"]
    parent = by_id[child.depends]
    records[parent.id]["result"]["curve"] = [{"samples": str(4800 * i), "wall_s": str(2.5 * i), "targets_explored": "5"}
                                             for i in (1, 2)]
    assert lineage_offset(parent, by_id, records) == (0.0, 0.0)
    assert lineage_offset(child, by_id, records) == (9600.0, 5.0)  # where the parent's curve ended
    records[child.id]["result"]["curve"][0]["wall_s"] = "3.0"
    curve, _ = continued_curve(child, by_id, records)
    assert float(curve[0]["samples"]) == 9600 + 4800 and float(curve[0]["wall_s"]) == 5.0 + 3.0
    assert [r["samples"] for r in continued_curve(parent, by_id, records)[0]] == ["4800", "9600"]  # fresh: as logged


def test_report_gives_the_range_of_training_budgets(tmp_path: Path) -> None:
    """One budget is printed as is; an amend entry that sets another makes the header give the range."""
    path = tmp_path / "grid.yaml"
    for amend, expected in (([], "**4,800 agent-samples per training cell**"),
                            ([{"match": {"reward": "global"}, "overrides": {"train.total_samples": 9600}}],
                             "**4,800 to 9,600 agent-samples (the Trainings table gives each) per training cell**")):
        path.write_text(yaml.safe_dump({**GRID, "amend": amend}, sort_keys=False))
        grid = load_grid(path)
        cells = expand(grid)
        report = write_report(grid, str(path), cells, fake_records(cells), tmp_path / "out", "x").read_text()
        assert expected in report


def test_transfer_matrix_has_a_row_for_a_backend_an_axis_value_sets(tmp_path: Path) -> None:
    """A grid listing only kinematic whose axis value trains on mujoco (a fine-tuning) still gets that row."""
    from mjswarm.ablate.analyses import transfer

    data = {**GRID, "train_backends": ["kinematic"], "exclude": [], "report": {},
            "axes": [{"name": "reward", "stage": "train", "values": {
                "local": {"env.reward_type": "local"},
                "global": {"env.reward_type": "global", "env.backend": "mujoco"}}}, GRID["axes"][1]]}
    path = tmp_path / "grid.yaml"
    path.write_text(yaml.safe_dump(data, sort_keys=False))
    grid = load_grid(path)
    cells = expand(grid)
    records = {c.id: r for c, r in zip(cells, fake_records(cells).values(), strict=True)}
    text, rows = transfer(grid, cells, {k: {**v, "status": "ok"} for k, v in records.items()})
    assert "| trained on mujoco |" in text.split("**reward=global**")[1]
    assert {r["train"] for r in rows if r["family"] == "reward=global"} == {"mujoco"}
