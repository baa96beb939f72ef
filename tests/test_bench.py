"""mjswarm-bench on a tiny budget: marl-eval's layout, the report, resuming, policy specs."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from mjswarm.bench.policies import parse_policies
from mjswarm.cli.bench import main
from mjswarm.typedconfig import ConfigError

ROOT = Path(__file__).resolve().parents[1]
MANIFEST = ROOT / "results" / "baselines" / "manifest.json"
METRICS = {"targets_explored", "agent_collisions", "obstacle_collisions", "return", "length", "physics_resets"}


def check_marl_eval_layout(block: dict, algos: set[str], episodes: int) -> None:
    """instadeepai/marl-eval's raw layout: env -> task -> algorithm -> run -> step_k / absolute_metrics (last),
    each step with an int step_count, every metric a list of per-episode numbers, as many runs per algorithm."""
    (env,) = block.values()
    for task, by_algo in env.items():
        assert set(by_algo) == algos, task
        assert len({len(runs) for runs in by_algo.values()}) == 1, f"{task}: unequal run counts"
        for runs in by_algo.values():
            for run in runs.values():
                assert list(run)[-1] == "absolute_metrics" and [k for k in run if k.startswith("step_")]
                for name, step in run.items():
                    metrics = {k: v for k, v in step.items() if k != "step_count"}
                    assert name == "absolute_metrics" or isinstance(step["step_count"], int)
                    assert METRICS <= set(metrics)
                    assert all(len(v) == episodes and all(isinstance(x, (int, float)) for x in v)
                               for v in metrics.values())


def test_tiny_bench_writes_scores_and_resumes(tmp_path: Path, capsys):
    out = tmp_path / "bench"
    args = ["--tasks", "thesis_fixed", "--episodes", "2", "--out", str(out), "--policies", "random", "heuristic"]
    assert main(args) == 0
    scores = json.loads((out / "scores.json").read_text())
    assert set(scores) == {"mjswarm", "summary", "metadata"}
    check_marl_eval_layout({"mjswarm": scores["mjswarm"]}, {"random", "heuristic"}, episodes=2)
    assert list(scores["mjswarm"]["thesis_fixed"]["random"]) == ["seed_0", "seed_1", "seed_2"]
    meta = scores["metadata"]
    assert meta["command"].startswith("mjswarm-bench --tasks thesis_fixed") and "commit" in meta
    assert meta["tasks"]["thesis_fixed"]["protocol"]["episodes"] == 2
    row = scores["summary"]["tasks"]["thesis_fixed"]["labels"]["thesis_fixed"]["policies"]["heuristic"]
    assert row["iqm"]["n"] == 6 and row["iqm"]["runs"] == 3 and row["normalised_iqm"] is None  # no planner here
    md = (out / "scores.md").read_text()
    assert "## thesis_fixed" in md and "| heuristic | 3 x 2 |" in md and "IQM targets_explored [95% CI]" in md

    parts = {p: p.stat().st_mtime_ns for p in (out / "parts").rglob("*.json")}
    assert len(parts) == 2
    capsys.readouterr()
    # a second bench into the same folder reuses finished parts and adds the planner: now scores normalise
    assert main([*args, "planner"]) == 0
    err = capsys.readouterr().err
    assert err.count("finished earlier, reused") == 2 and "thesis_fixed / planner: 1 run(s)" in err
    assert all(p.stat().st_mtime_ns == t for p, t in parts.items())
    scores = json.loads((out / "scores.json").read_text())
    check_marl_eval_layout({"mjswarm": scores["mjswarm"]}, {"random", "heuristic", "planner"}, episodes=2)
    assert list(scores["mjswarm"]["thesis_fixed"]["planner"]) == ["seed_0", "seed_1", "seed_2"]  # one run, listed 3x
    agg = scores["summary"]["aggregate"]
    assert agg["planner"]["mean"]["value"] == pytest.approx(1.0) and abs(agg["random"]["mean"]["value"]) < 1e-9
    assert 0 < agg["heuristic"]["iqm"]["value"] < 1
    assert "## Over tasks" in (out / "scores.md").read_text()
    # a part that cannot be read (a torn file from another writer) is computed again; the others are reused
    (out / "parts" / "thesis_fixed" / "heuristic.json").write_text("{")
    assert main(args) == 0
    err = capsys.readouterr().err
    assert "random: finished earlier" in err and "heuristic: 3 run(s)" in err
    # another protocol recomputes instead of mixing episode counts
    assert main(["--tasks", "thesis_fixed", "--policies", "random", "--episodes", "1", "--out", str(out)]) == 0
    assert "reused" not in capsys.readouterr().err
    assert len(json.loads((out / "parts" / "thesis_fixed" / "random.json").read_text())["runs"]["seed_0"]
               ["episodes"]["thesis_fixed"]) == 1


def test_each_scenario_is_its_own_marl_eval_environment():
    from mjswarm.bench.scores import marl_eval_env
    from mjswarm.tasks import get_task

    assert marl_eval_env(get_task("thesis_rich")) == "mjswarm"  # marl-eval wants one metric set per environment
    assert marl_eval_env(get_task("coverage", allow_unavailable=True)) == "mjswarm_coverage"


def test_policy_specs():
    families = parse_policies(["baselines"], MANIFEST)
    manifest = json.loads(MANIFEST.read_text())["runs"]
    assert {f.name for f in families} == {r["algo"] for r in manifest}
    for family in families:
        assert family.kind == "learned" and [r.key for r in family.runs] == ["seed_0", "seed_1", "seed_2"]
        samples = {r["seed"]: r["agent_samples"] for r in manifest if r["algo"] == family.name}
        assert all(run.step_count == samples[run.seed] and len(run.sha256) == 64 for run in family.runs)
    paths = [r["checkpoint"] for r in manifest if r["algo"] == "ippo"]
    named = parse_policies([f"mine={ROOT / paths[0]},{ROOT / paths[1]}", str(ROOT / paths[2])])
    assert [s.name for s in named] == ["mine", "thesis_rich_ippo_s2"] and len(named[0].runs) == 2
    with pytest.raises(ConfigError, match="repeat a training seed"):
        parse_policies([f"twice={ROOT / paths[0]},{ROOT / paths[0]}"])
    with pytest.raises(ConfigError, match="no such checkpoint"):
        parse_policies(["no/such/run"])
    with pytest.raises(ConfigError, match="named twice"):
        parse_policies(["random", "random"])


def test_bench_bad_input_fails_before_work(tmp_path: Path, capsys):
    assert main(["--tasks", "thesis_rihc", "--out", str(tmp_path / "b")]) == 2
    assert "unknown task 'thesis_rihc'" in capsys.readouterr().err
    assert main(["--tasks", "thesis_rich", "--policies", "nope", "--out", str(tmp_path / "b")]) == 2
    assert "no such checkpoint" in capsys.readouterr().err
    assert main(["--tasks", "thesis_rich", "--episodes", "0", "--out", str(tmp_path / "b")]) == 2
    assert not (tmp_path / "b").exists()


def test_read_commit_follows_a_worktree_git_file(tmp_path: Path) -> None:
    """A git worktree's checkout has a `.git` file naming its own git dir; refs live in the common dir."""
    from mjswarm.bench.run import read_commit

    common = tmp_path / "repo.git"
    (common / "refs" / "heads").mkdir(parents=True)
    (common / "refs" / "heads" / "main").write_text("a" * 40 + "\n")
    wt_git = common / "worktrees" / "wt"
    wt_git.mkdir(parents=True)
    (wt_git / "commondir").write_text("../..\n")
    checkout = tmp_path / "wt"
    (checkout / "pkg").mkdir(parents=True)
    (checkout / ".git").write_text(f"gitdir: {wt_git}\n")
    (wt_git / "HEAD").write_text("b" * 40 + "\n")  # detached
    assert read_commit(checkout / "pkg" / "x.py") == "b" * 40
    (wt_git / "HEAD").write_text("ref: refs/heads/main\n")
    assert read_commit(checkout / "pkg" / "x.py") == "a" * 40
