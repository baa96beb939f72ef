"""mjswarm's tasks as a BenchMARL task family: every task is there, and BenchMARL's own experiment trains on one."""

from __future__ import annotations

import pytest

pytest.importorskip("benchmarl")

from benchmarl.algorithms import IppoConfig, MappoConfig  # noqa: E402
from benchmarl.experiment import Experiment, ExperimentConfig  # noqa: E402
from benchmarl.models.mlp import MlpConfig  # noqa: E402

from mjswarm.benchmarl import MjswarmTask  # noqa: E402
from mjswarm.tasks import task_names  # noqa: E402


def test_every_named_task_is_a_benchmarl_task_with_a_yaml():
    assert [t.name.lower() for t in MjswarmTask] == task_names()
    for member in MjswarmTask:
        task = member.get_from_yaml()
        env = task.get_env_fun(num_envs=2, continuous_actions=True, seed=0, device="cpu")()
        try:
            assert task.group_map(env) == {"rover": [f"rover_{i}" for i in range(env.cfg.num_agents)]}
            assert ("rover", "observation") in task.observation_spec(env).keys(True)
            assert task.action_spec(env)["rover", "action"].shape == (env.cfg.num_agents, 2)
            assert (task.state_spec(env) is not None) == ("state" in env.observation_spec.keys())
        finally:
            env.close()
    with pytest.raises(ValueError, match="continuous"):
        MjswarmTask.THESIS_RICH.get_task({}).get_env_fun(2, False, 0, "cpu")


@pytest.mark.parametrize("algorithm", [MappoConfig, IppoConfig])
def test_benchmarl_trains_on_an_mjswarm_task(algorithm, tmp_path):
    """BenchMARL's Experiment, its algorithm and models from its own yamls, on a tiny budget."""
    config = ExperimentConfig.get_from_yaml()
    config.sampling_device = config.train_device = config.buffer_device = "cpu"
    config.max_n_iters = 2
    config.on_policy_collected_frames_per_batch = 40
    config.on_policy_n_envs_per_worker = 4
    config.on_policy_n_minibatch_iters = 1
    config.on_policy_minibatch_size = 20
    config.evaluation = False
    config.loggers = []
    config.create_json = False
    config.checkpoint_interval = 0
    config.save_folder = str(tmp_path)
    task = MjswarmTask.THESIS_RICH.get_task({"max_steps": 10, "occupancy_grid": False})  # an MLP critic: no grid
    experiment = Experiment(task=task, algorithm_config=algorithm.get_from_yaml(), seed=0, config=config,
                            model_config=MlpConfig.get_from_yaml(), critic_model_config=MlpConfig.get_from_yaml())
    experiment.run()
    assert experiment.n_iters_performed == 2
    assert experiment.total_frames == 80


def test_the_comparison_keeps_benchmarl_s_batches(tmp_path):
    """On-policy: one 100-step episode per environment per batch; off-policy: BenchMARL's own 6,000 frames between
    its optimiser rounds (whole steps of the environments); the budget in frames of the whole swarm."""
    from mjswarm.benchmarl_policy import experiment_config

    on = experiment_config("thesis_rich", "mappo", 5_000_000, 16, tmp_path / "on", 20)
    off = experiment_config("thesis_rich", "masac", 5_000_000, 16, tmp_path / "off", 20)
    assert on.on_policy_collected_frames_per_batch == 1600 and on.max_n_frames == 5_000_000 // 7
    assert off.off_policy_collected_frames_per_batch == 6000 and off.off_policy_n_envs_per_worker == 16
    assert off.checkpoint_interval == 20 * 6000
    assert experiment_config("thesis_rich", "masac", 5_000_000, 7, tmp_path / "odd", 1)\
        .off_policy_collected_frames_per_batch == 5999


def test_compare_script_trains_scores_and_resumes(tmp_path, monkeypatch):
    """scripts/benchmarl_compare.py on a tiny budget: a run's JSON with its protocol-scored episodes, the summary,
    and a rerun that skips the finished run."""
    import json
    from pathlib import Path

    monkeypatch.syspath_prepend(str(Path(__file__).resolve().parents[1] / "scripts"))
    import benchmarl_compare

    args = ["--out", str(tmp_path), "--algorithms", "ippo", "--seeds", "0", "--samples", "560", "--envs", "2",
            "--episodes", "2"]
    assert benchmarl_compare.main(args) == 0
    run = json.loads((tmp_path / "runs" / "ippo_s0.json").read_text())
    assert run["agent_samples"] == 560 and len(run["episodes"]) == 2 and run["metric"] == "targets_explored"
    assert run["curve"]["agent_samples"] == [560]  # one batch of 2 environments x 40 steps x 7 rovers
    summary = json.loads((tmp_path / "summary.json").read_text())
    assert summary["algorithms"]["ippo"]["mean"] == pytest.approx(run["mean"])
    (row,) = summary["runs"]
    assert (row["algorithm"], row["seed"], row["last_tenth"]) == ("ippo", 0, None)  # one batch: no tenths
    assert "| ippo | 0 |" in (tmp_path / "summary.md").read_text()
    assert not (tmp_path / "curves.png").exists()  # its one batch finished no episode: no curve to draw
    stamp = (tmp_path / "runs" / "ippo_s0.json").stat().st_mtime_ns
    assert benchmarl_compare.main(args) == 0  # finished runs are kept, not trained again
    assert (tmp_path / "runs" / "ippo_s0.json").stat().st_mtime_ns == stamp

    # the score table plays it as the family benchmarl-ippo where its observations fit, and skips the rest
    from mjswarm.bench.policies import parse_policies
    from mjswarm.bench.run import run_bench
    from mjswarm.tasks import get_task

    (spec,) = parse_policies([f"benchmarl={tmp_path}"])
    assert (spec.name, spec.kind, spec.trained_on, [r.seed for r in spec.runs]) == ("benchmarl-ippo", "benchmarl",
                                                                                   "thesis_rich", [0])
    assert spec.runs[0].step_count == 560
    tasks = [get_task("thesis_rich"), get_task("scalability")]
    assert [spec.plays(t) for t in tasks] == [True, False]
    summary = run_bench(tasks, [spec], tmp_path / "bench", episodes=2)
    assert list(summary["tasks"]["thesis_rich"]["labels"].values())[0]["policies"]["benchmarl-ippo"]["mean"]
    assert not (tmp_path / "bench" / "parts" / "scalability").exists()
    part = json.loads((tmp_path / "bench" / "parts" / "thesis_rich" / "benchmarl-ippo.json").read_text())
    assert [r["targets_explored"] for r in next(iter(part["runs"]["seed_0"]["episodes"].values()))] == run["episodes"]


def test_the_summary_covers_every_finished_run_and_reads_their_curves(tmp_path, monkeypatch):
    """summary.json sums up every run in OUT/runs, not only the command's: per algorithm over seeds x episodes, per
    run its quartiles and curve (tenths of 20 batches; a run without ``curve`` reads OUT/curves/ALGO_sSEED.csv);
    runs of two tasks in one folder are refused."""
    import json
    from pathlib import Path

    monkeypatch.syspath_prepend(str(Path(__file__).resolve().parents[1] / "scripts"))
    import benchmarl_compare

    (tmp_path / "runs").mkdir()
    returns = [float(i) for i in range(20)]
    base = {"task": "thesis_rich", "agent_samples": 20, "agent_samples_per_s": 5.0, "metric": "targets_explored"}
    (tmp_path / "runs" / "masac_s1.json").write_text(json.dumps({
        **base, "algorithm": "masac", "seed": 1, "episodes": [1.0, 2.0, 3.0, 4.0], "mean": 2.5,
        "curve": {"agent_samples": list(range(1, 21)), "mean_return": returns}}))
    (tmp_path / "runs" / "masac_s0.json").write_text(json.dumps({
        **base, "algorithm": "masac", "seed": 0, "episodes": [5.0, 5.0, 5.0, 5.0], "mean": 5.0}))
    (tmp_path / "curves").mkdir()
    (tmp_path / "curves" / "masac_s0.csv").write_text(
        "iteration,agent_samples,mean_return\n" + "".join(f"{i},{i},{9.0 if i == 7 else 1.0}\n" for i in range(1, 21)))
    summary = benchmarl_compare.summarise(tmp_path)
    masac = summary["algorithms"]["masac"]
    assert (masac["seeds"], masac["mean"], masac["iqm"]) == ([0, 1], 3.75, 4.25)
    s0, s1 = summary["runs"]
    assert (s0["peak"], s0["peak_at"], s0["last_tenth"], s0["first_tenth"]) == (9.0, 7.0, 1.0, 1.0)
    assert (s1["first_tenth"], s1["last_tenth"], s1["previous_tenth"], s1["peak_at"]) == (0.5, 18.5, 16.5, 20)
    assert s1["quartiles"] == [1.75, 2.5, 3.25]
    assert "| masac | 1 | 2.5 | 2.5 | 1.75 / 2.5 / 3.25 | 5 | 0.5 | 19.0 (0.0M) | 18.5 | 16.5 | +2.0 |" in \
        benchmarl_compare.summary_markdown(summary)
    assert benchmarl_compare.plot_return_curves(tmp_path, tmp_path / "curves.png")
    assert (tmp_path / "curves.png").stat().st_size > 5000
    (tmp_path / "runs" / "ippo_s0.json").write_text(json.dumps({**base, "task": "coverage", "algorithm": "ippo",
                                                               "seed": 0, "episodes": [1.0], "mean": 1.0}))
    with pytest.raises(ValueError, match="several tasks"):
        benchmarl_compare.summarise(tmp_path)


def test_compare_script_resumes_a_killed_training_and_saves_a_policy_that_reloads(tmp_path, monkeypatch):
    """A training killed right after its second checkpoint (of 4 batches) continues from it when rerun: 2 batches'
    frames restored, 2 trained, not 4; each checkpoint leaves only itself on the disk, the restored one included;
    the saved policy reloads into a fresh experiment and plays the same episode; the finished run's checkpoints
    are gone."""
    from pathlib import Path

    from mjswarm.benchmarl_policy import CheckpointedExperiment

    monkeypatch.syspath_prepend(str(Path(__file__).resolve().parents[1] / "scripts"))
    import benchmarl_compare

    folder, policy_file = tmp_path / "ippo_s0", tmp_path / "policies" / "ippo_s0.pt"
    batch = 2 * 100 * 7  # 2 environments x one 100-step episode x 7 rovers: agent-samples per collected batch
    save = CheckpointedExperiment._save_experiment
    on_disk = []

    def killed_after_the_second(self):
        save(self)
        on_disk.append(sorted(p.name for p in folder.glob("*/checkpoints/*")))
        if self.total_frames == 400:  # frames: swarm steps
            raise KeyboardInterrupt

    monkeypatch.setattr(CheckpointedExperiment, "_save_experiment", killed_after_the_second)
    with pytest.raises(KeyboardInterrupt):
        benchmarl_compare.train_and_score("thesis_rich", "ippo", 0, 4 * batch, 2, 1, folder, policy_file, 1)
    assert benchmarl_compare.latest_checkpoint(folder).stem == "checkpoint_400" and not policy_file.exists()
    run = benchmarl_compare.train_and_score("thesis_rich", "ippo", 0, 4 * batch, 2, 1, folder, policy_file, 1)
    assert run["resumed_from_agent_samples"] == 2 * batch and run["agent_samples"] == 4 * batch
    assert on_disk == [[f"checkpoint_{frames}.pt"] for frames in (200, 400, 600, 800)]
    # the learning curve is whole across the kill: the restored checkpoint carried its first two batches
    assert run["curve"]["agent_samples"] == [batch, 2 * batch, 3 * batch, 4 * batch]
    assert len(run["curve"]["mean_return"]) == 4
    assert benchmarl_compare.latest_checkpoint(folder) is None and policy_file.is_file()
    policy = benchmarl_compare.load_trained_policy("thesis_rich", "ippo", policy_file, tmp_path / "reload")
    assert benchmarl_compare.score(policy, "thesis_rich", 1) == run["episodes"]


@pytest.mark.slow
def test_the_off_policy_algorithm_trains_scores_and_reloads(tmp_path, monkeypatch):
    """MASAC, the comparison's off-policy algorithm, through the script on one collected batch (200 swarm steps,
    then BenchMARL's 1,000 optimiser steps): its run JSON, its saved policy reloading to the same episodes."""
    import json
    from pathlib import Path

    monkeypatch.syspath_prepend(str(Path(__file__).resolve().parents[1] / "scripts"))
    import benchmarl_compare

    args = ["--out", str(tmp_path), "--algorithms", "masac", "--seeds", "0", "--samples", "1400", "--envs", "2",
            "--episodes", "1"]
    assert benchmarl_compare.main(args) == 0
    run = json.loads((tmp_path / "runs" / "masac_s0.json").read_text())
    assert run["algorithm"] == "masac" and run["agent_samples"] == 1400 and len(run["episodes"]) == 1
    policy = benchmarl_compare.load_trained_policy("thesis_rich", "masac", Path(run["policy"]), tmp_path / "reload")
    assert benchmarl_compare.score(policy, "thesis_rich", 1) == run["episodes"]
