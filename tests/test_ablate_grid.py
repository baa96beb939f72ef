"""Grid files: strict validation before any work, expansion into cells, digests."""

from __future__ import annotations

from pathlib import Path

import pytest
import yaml
from helpers import two_axis_grid

from mjswarm.ablate.cells import expand
from mjswarm.ablate.grid import load_grid
from mjswarm.typedconfig import ConfigError

BASE = {
    **two_axis_grid("g", {"default": {}, "dt": {"env.mujoco.timestep": 0.002}, "lat": {"env.action_latency": 1}}),
    "budgets": {"train_samples": 4800, "eval_episodes": 4},
}


def write(tmp: Path, data: dict) -> Path:
    path = tmp / "grid.yaml"
    path.write_text(yaml.safe_dump(data, sort_keys=False))
    return path


def with_change(path: tuple, value) -> dict:
    data = yaml.safe_load(yaml.safe_dump(BASE, sort_keys=False))
    node = data
    for key in path[:-1]:
        node = node[key]
    node[path[-1]] = value
    return data


def test_expansion_counts_and_labels(tmp_path: Path) -> None:
    cells = expand(load_grid(write(tmp_path, BASE)))
    trains = [c for c in cells if c.kind == "train"]
    evals = [c for c in cells if c.kind == "eval"]
    assert len(trains) == 2 * 2 * 2  # backends x rewards x seeds
    assert len(evals) == len(trains) * (1 + 3)  # kinematic: reference only; mujoco: every knob value
    assert len({c.id for c in cells}) == len(cells)
    lat = [c for c in evals if c.labels["knob"] == "lat"]
    assert lat and all(c.config["env"]["action_latency"] == 1 and c.labels["eval_backend"] == "mujoco" for c in lat)
    dt = next(c for c in evals if c.labels["knob"] == "dt")
    assert dt.config["env"]["mujoco"]["timestep"] == 0.002 and dt.config["env"]["backend"] == "mujoco"
    train = next(c for c in trains if c.id == dt.depends)
    assert train.config["train"]["total_samples"] == 4800
    assert train.config["env"]["reward_type"] == dt.config["env"]["reward_type"]
    assert dt.config["env"]["num_envs"] == 4  # min(eval_num_envs, eval_episodes)


def test_digest_follows_the_config(tmp_path: Path) -> None:
    a = {c.id: c.digest for c in expand(load_grid(write(tmp_path, BASE)))}
    b = {c.id: c.digest for c in expand(load_grid(write(tmp_path, with_change(("budgets", "train_samples"), 9600))))}
    assert a.keys() == b.keys()
    assert all(a[k] != b[k] for k in a)  # every evaluation depends on its (changed) training
    c = {c.id: c.digest for c in expand(load_grid(write(tmp_path, with_change(("budgets", "eval_episodes"), 5))))}
    assert all((a[k] == c[k]) == (".on-" not in k) for k in a)  # trainings unchanged, evaluations changed


@pytest.mark.parametrize(
    ("path", "value", "message"),
    [
        (("seedz",), [0], "did you mean 'seeds'"),
        (("budgets", "train_sample"), 1, "did you mean 'budgets.train_samples'"),
        (("axes", 0, "stag"), "train", "did you mean 'axes[0].stage'"),
        (("overrides",), {"evn.num_envs": 2}, "did you mean 'env'"),
        (("axes", 1, "values", "lat"), {"env.latency": 1}, "did you mean 'env.action_latency'"),
        (("axes", 1, "values", "lat"), {"wrappers.action_latency": 1}, "unknown section 'wrappers'"),
        (("train_backends",), ["kinematik"], "not one of"),
        (("axes", 1, "stage"), "test", "not one of"),
        (("seeds",), [0, 0], "repeats"),
        (("report",), {"knob_axis": "reward"}, "not an eval axis"),
        (("report",), {"effect_axes": ["reward"]}, "report.effect_axes: 'reward' is not an eval axis"),
        (("report",), {"thesis": [{"match": {"rewrd": "local"}, "label": "x", "targets": 1}]}, "did you mean 'reward'"),
        (("axes", 0, "init_from"), {"global": "nope"}, "names a value the axis does not have"),
        (("axes", 0, "init_from"), {"global": "global"}, "starts from itself"),
        (("axes", 0, "init_from"), {"global": "local", "local": "global"}, "starts from itself"),
        (("axes", 1, "init_from"), {"dt": "default"}, "only a train-stage axis"),
        (("axes", 0, "values", "global"), {"train.init_from": "x.pt"}, "set by the axis's init_from"),
        (("amend",), [{"match": {"knob": "dt"}, "overrides": {"train.total_samples": 1}}], "amend[0].match: unknown"),
        (("amend",), [{"match": {"reward": "globl"}, "overrides": {}}], "not one of"),
        (("amend",), [{"match": {"reward": "global"}, "overrides": {"trian.seed": 1}}], "did you mean 'train'"),
        (("amend",), [{"match": {"reward": "global"}}], "must be {match"),
    ],
)
def test_invalid_grids_fail_before_any_work(tmp_path: Path, path: tuple, value, message: str) -> None:
    data = with_change(path, value)
    with pytest.raises(ConfigError, match=message.replace("(", r"\(").replace("[", r"\[")):
        expand(load_grid(write(tmp_path, data)))


def test_invalid_cell_config_names_the_cell(tmp_path: Path) -> None:
    data = with_change(("axes", 1, "values", "dt"), {"env.mujoco.timestep": -1.0})
    cell = r"cell train\.kinematic\.reward=local\.s0\.on-mujoco\.knob=dt: env\.mujoco\.timestep"
    with pytest.raises(ConfigError, match=cell):
        expand(load_grid(write(tmp_path, data)))
    data = with_change(("axes", 0, "values", "global"), {"env.num_agnts": 3})
    with pytest.raises(ConfigError, match="did you mean 'env.num_agents'"):
        expand(load_grid(write(tmp_path, data)))


def test_base_file_is_resolved_relative_to_the_grid(tmp_path: Path) -> None:
    (tmp_path / "sub").mkdir()
    (tmp_path / "sub" / "base.yaml").write_text(yaml.safe_dump({"env": {"max_steps": 33}}))
    data = with_change(("base",), "sub/base.yaml")
    cells = expand(load_grid(write(tmp_path, data)))
    assert all(c.config["env"]["max_steps"] == 33 for c in cells)
    with pytest.raises(ConfigError, match="does not exist"):
        load_grid(write(tmp_path, with_change(("base",), "nope.yaml")))


@pytest.mark.parametrize("path", sorted(Path(__file__).parents[1].joinpath("configs", "ablations").glob("*.yaml")))
def test_committed_grids_are_valid(path: Path) -> None:
    cells = expand(load_grid(path))
    assert any(c.kind == "train" for c in cells) and any(c.kind == "eval" for c in cells)


def test_exclude_drops_matching_cells_only(tmp_path: Path) -> None:
    drop = [{"reward": "global", "train_backend": "mujoco"}, {"knob": "lat", "reward": "local"}]
    data = with_change(("exclude",), drop)
    cells = expand(load_grid(write(tmp_path, data)))
    trains = [c for c in cells if c.kind == "train"]
    assert len(trains) == 3 * 2 and not any(c.id.startswith("train.mujoco.reward=global") for c in trains)
    lat = [c for c in cells if c.labels.get("knob") == "lat"]
    assert lat and all(c.labels["reward"] == "global" for c in lat)
    with pytest.raises(ConfigError, match="did you mean 'knob'"):
        load_grid(write(tmp_path, with_change(("exclude",), [{"knobb": "lat"}])))


def test_digest_survives_a_new_config_field_but_not_a_changed_default() -> None:
    """Digests hash only the values that differ from the dataclass defaults: a config that grows a field
    (at a default that keeps the old behaviour) keeps its finished cells; a changed default that a cell
    relied on, or a changed value, changes the digest."""
    from mjswarm.ablate.cells import _non_default

    old_defaults = {"algo": {"clip": 0.2, "epochs": 5}, "env": {"num_envs": 8}}
    cell = {"algo": {"clip": 0.2, "epochs": 10}, "env": {"num_envs": 8}}
    before = _non_default(cell, old_defaults)
    assert before == {"algo": {"epochs": 10}}
    grown_defaults = {**old_defaults, "algo": {**old_defaults["algo"], "entropy_coef": 0.0}}
    assert _non_default({**cell, "algo": {**cell["algo"], "entropy_coef": 0.0}}, grown_defaults) == before
    changed_default = {**old_defaults, "algo": {"clip": 0.3, "epochs": 5}}
    assert _non_default(cell, changed_default) != before
    assert _non_default({**cell, "env": {"num_envs": 16}}, old_defaults) != before


def test_a_train_axis_value_may_set_its_own_budget(tmp_path: Path) -> None:
    grid = {**BASE, "axes": [{"name": "algo", "stage": "train",
                              "values": {"ippo": {}, "long": {"train.total_samples": 12345}}}]}
    cells = expand(load_grid(write(tmp_path, grid)))
    budgets = {c.labels["algo"]: c.config["train"]["total_samples"] for c in cells if c.kind == "train"}
    assert budgets == {"ippo": BASE["budgets"]["train_samples"], "long": 12345}
    assert {c.config["train"]["seed"] for c in cells if c.kind == "train"} == set(BASE["seeds"])


def test_amend_changes_only_the_trainings_it_matches(tmp_path: Path) -> None:
    """A longer budget for global reward on mujoco only: those trainings (and their evaluations) change, every
    other cell keeps its config and digest, so --resume and --reuse keep their results."""
    plain = expand(load_grid(write(tmp_path, BASE)))
    amended = {**BASE, "amend": [{"match": {"reward": "global", "train_backend": "mujoco"},
                                  "overrides": {"train.total_samples": 9600}}]}
    cells = expand(load_grid(write(tmp_path, amended)))
    assert [c.id for c in cells] == [c.id for c in plain]
    before = {c.id: c for c in plain}
    for c in cells:
        hit = c.labels["reward"] == "global" and c.labels["train_backend"] == "mujoco"
        if c.kind == "train":
            assert c.config["train"]["total_samples"] == (9600 if hit else 4800)
        assert (c.digest != before[c.id].digest) == hit, c.id


def test_fine_tunings_depend_on_the_training_they_start_from(tmp_path: Path) -> None:
    """init_from: global-reward trainings start from the local-reward training of the same seed and backend, and
    its digest is part of theirs (retraining it retrains them; their evaluations follow)."""
    tuned = with_change(("axes", 0, "init_from"), {"global": "local"})
    cells = {c.id: c for c in expand(load_grid(write(tmp_path, tuned)))}
    child = cells["train.mujoco.reward=global.s1"]
    assert child.depends == "train.mujoco.reward=local.s1"
    assert cells["train.kinematic.reward=local.s0"].depends is None
    plain = {c.id: c.digest for c in expand(load_grid(write(tmp_path, BASE)))}
    assert child.digest != plain[child.id] and cells["train.mujoco.reward=local.s1"].digest == plain[child.depends]
    parent_changed = yaml.safe_load(yaml.safe_dump(tuned, sort_keys=False))
    parent_changed["axes"][0]["values"]["local"] = {"env.reward_type": "local", "algo.epochs": 4}
    again = {c.id: c.digest for c in expand(load_grid(write(tmp_path, parent_changed)))}
    assert again[child.id] != child.digest
    evals = [c.id for c in cells.values() if c.depends == child.id]
    assert evals and all(again[e] != cells[e].digest for e in evals)


def test_scalability_grid_trains_exactly_the_thesis_grids_rich_policies() -> None:
    """results/scalability evaluates results/thesis's policies (``--reuse``): their digests must agree."""
    root = Path(__file__).resolve().parents[1] / "configs" / "ablations"
    trainings = [c for c in expand(load_grid(root / "scalability.yaml")) if c.kind == "train"]
    scalability = {c.labels["policy"] + c.labels["seed"]: c.digest for c in trainings if c.depends is None}
    thesis = {f"{c.labels['algo']}_{c.labels['reward']}{c.labels['seed']}": c.digest
              for c in expand(load_grid(root / "thesis.yaml")) if c.kind == "train" and c.labels["layout"] == "rich"}
    assert scalability and all(thesis.get(k) == v for k, v in scalability.items()), (scalability, thesis)
    # the continued MAPPO-global policies are results/thesis_global_long's (--reuse results/thesis_global_long)
    continued = {c.labels["seed"]: c.digest for c in trainings if c.depends is not None}
    wanted = ("mappo", "twice", "rich")
    longer = {c.labels["seed"]: c.digest for c in expand(load_grid(root / "thesis_global_long.yaml"))
              if c.kind == "train" and (c.labels["algo"], c.labels["budget"], c.labels["layout"]) == wanted}
    assert continued and continued == longer


def test_occupancy_grid_starts_from_the_thesis_grids_mappo_baselines() -> None:
    """results/occupancy fine-tunes results/thesis's MAPPO mixed/rich policies (``--reuse``): digests must agree."""
    root = Path(__file__).resolve().parents[1] / "configs" / "ablations"
    cells = expand(load_grid(root / "occupancy.yaml"))
    fresh = {c.labels["seed"]: c.digest for c in cells if c.kind == "train" and c.depends is None}
    thesis = {c.labels["seed"]: c.digest for c in expand(load_grid(root / "thesis.yaml")) if c.kind == "train"
              and (c.labels["algo"], c.labels["reward"], c.labels["layout"]) == ("mappo", "mixed", "rich")}
    assert fresh and fresh == thesis
    tuned = [c for c in cells if c.kind == "train" and c.depends is not None]
    assert {c.config["env"]["occupancy"] for c in tuned} == {"raster", "rendered"}
    assert all(c.config["env"]["backend"] == "mujoco" for c in tuned)


def test_global_long_grid_continues_the_thesis_grids_global_trainings() -> None:
    """results/thesis_global_long starts from results/thesis's 7-rover global-reward trainings (``--reuse``) and
    continues each for as many samples again."""
    root = Path(__file__).resolve().parents[1] / "configs" / "ablations"
    cells = [c for c in expand(load_grid(root / "thesis_global_long.yaml")) if c.kind == "train"]
    key = ("algo", "layout", "seed")
    base = {tuple(c.labels[k] for k in key): c for c in cells if c.labels["budget"] == "base"}
    thesis = {tuple(c.labels[k] for k in key): c.digest for c in expand(load_grid(root / "thesis.yaml"))
              if c.kind == "train" and c.labels["reward"] == "global" and c.labels["layout"] in ("rich", "fixed")}
    assert base and all(thesis[k] == c.digest for k, c in base.items())
    for c in (c for c in cells if c.labels["budget"] == "twice"):
        parent = base[tuple(c.labels[k] for k in key)]
        assert c.depends == parent.id
        assert c.config["train"]["total_samples"] == parent.config["train"]["total_samples"]


def test_one_eval_axis_at_a_time_moves_one_knob_per_evaluation(tmp_path: Path) -> None:
    data = yaml.safe_load(yaml.safe_dump(BASE, sort_keys=False))
    data["axes"].append({"name": "fault", "stage": "eval",
                         "values": {"none": {}, "dropout": {"env.faults.beam_dropout": 0.2}}})
    every = [c for c in expand(load_grid(write(tmp_path, data))) if c.kind == "eval"]
    data["one_eval_axis_at_a_time"] = True
    single = [c for c in expand(load_grid(write(tmp_path, data))) if c.kind == "eval"]
    assert {(c.labels["knob"], c.labels["fault"]) for c in every if c.labels["eval_backend"] == "mujoco"} == {
        (k, f) for k in ("default", "dt", "lat") for f in ("none", "dropout")}
    assert {(c.labels["knob"], c.labels["fault"]) for c in single if c.labels["eval_backend"] == "mujoco"} == {
        ("default", "none"), ("dt", "none"), ("lat", "none"), ("default", "dropout")}
    # the fault axis varies on the kinematic backend too; the knob axis does not
    assert {c.labels["fault"] for c in single if c.labels["eval_backend"] == "kinematic"} == {"none", "dropout"}
    # evaluations at both references keep the digest they had before the axis existed
    before = {c.id: c.digest for c in expand(load_grid(write(tmp_path, BASE))) if c.kind == "eval"}
    after = {c.id.removesuffix(".fault=none"): c.digest for c in single if c.labels["fault"] == "none"}
    assert after == before


def test_fidelity_knobs_grid_evaluates_the_ladders_kinematic_policies() -> None:
    """results/fidelity_knobs evaluates results/fidelity's kinematic policies (``--reuse``): digests must agree."""
    root = Path(__file__).resolve().parents[1] / "configs" / "ablations"
    knobs = {c.labels["seed"]: c.digest for c in expand(load_grid(root / "fidelity_knobs.yaml")) if c.kind == "train"}
    ladder = {c.labels["seed"]: c.digest for c in expand(load_grid(root / "fidelity_scratch.yaml"))
              if c.kind == "train" and c.labels["trained"] == "kinematic"}
    fidelity = {c.labels["seed"]: c.digest for c in expand(load_grid(root / "fidelity.yaml"))
                if c.kind == "train" and c.labels["trained"] == "kinematic"}
    assert knobs and knobs == fidelity == ladder
    tuned = {c.id: c.digest for c in expand(load_grid(root / "fidelity.yaml"))}
    scratch = {c.id: c.digest for c in expand(load_grid(root / "fidelity_scratch.yaml")) if c.id in tuned}
    assert len(scratch) == len(tuned) and all(tuned[k] == v for k, v in scratch.items())


def test_discount_detector_grid_reuses_the_default_and_the_screens_seed() -> None:
    """results/learner_discount_detector reuses learner_memory's default trainings and the screen's seed 0 of its
    arm (``--reuse``): their digests must agree."""
    root = Path(__file__).resolve().parents[1] / "configs" / "ablations"

    def trainings(name: str) -> dict[str, str]:
        return {c.id: c.digest for c in expand(load_grid(root / name)) if c.kind == "train"}

    study, memory, screen = (trainings(f"{n}.yaml") for n in ("learner_discount_detector", "learner_memory",
                                                               "learner_screen"))
    default = [k for k in study if "feedforward_10m" in k]
    assert len(default) == 3 and all(memory.get(k) == study[k] for k in default)
    arm = "train.kinematic.actor=gamma_090_nearby_cov_r5.s0"
    assert screen[arm] == study[arm]


def test_gru_recipe_grid_reuses_the_feed_forward_recipe() -> None:
    """results/learner_gru_recipe reuses learner_discount_detector's three trainings of the feed-forward recipe."""
    root = Path(__file__).resolve().parents[1] / "configs" / "ablations"
    study, earlier = ({c.id: c.digest for c in expand(load_grid(root / f"{n}.yaml")) if c.kind == "train"}
                      for n in ("learner_gru_recipe", "learner_discount_detector"))
    reused = [k for k in study if "actor=gamma_090_nearby_cov_r5." in k]
    assert len(reused) == 3 and all(earlier.get(k) == study[k] for k in reused)


def _base_chain(path: Path) -> list[Path]:
    chain = []
    while (base := (yaml.safe_load(path.read_text()) or {}).get("base")) is not None:
        path = (path.parent / base).resolve()
        chain.append(path)
    return chain


@pytest.mark.parametrize("path", sorted(Path(__file__).parents[1].joinpath("configs", "ablations").glob("*.yaml")),
                         ids=lambda p: p.stem)
def test_studies_stand_on_frozen_bases(path: Path) -> None:
    """A study's cells must not move when the default recipe does (their digests would, and ``--resume`` would train
    them again): every grid builds on a frozen base (feedforward*.yaml, previous.yaml, thesis/), never on
    configs/default.yaml, configs/ippo.yaml or configs/quick.yaml."""
    configs = Path(__file__).resolve().parents[1] / "configs"
    moving = {configs / "default.yaml", configs / "ippo.yaml", configs / "quick.yaml"}
    chain = _base_chain(path)
    assert not moving & set(chain), f"{path.name} builds on {[str(p.relative_to(configs)) for p in chain]}"


def test_baselines_train_the_default_recipe() -> None:
    """The committed baselines are the default learner: each training cell of the baselines grid is
    configs/default.yaml (MAPPO) or configs/ippo.yaml (IPPO) with only the grid's run settings and budget changed."""
    from mjswarm.config import load_config
    from mjswarm.typedconfig import to_dict

    configs = Path(__file__).resolve().parents[1] / "configs"
    run_only = {"device", "checkpoint_every", "torch_threads", "total_samples", "seed", "final_eval_episodes",
                "progress", "tensorboard", "out_dir", "run_name", "log_every"}
    for cell in (c for c in expand(load_grid(configs / "ablations" / "baselines.yaml")) if c.kind == "train"):
        preset = to_dict(load_config(configs / ("ippo.yaml" if cell.labels["algo"] == "ippo" else "default.yaml")))
        for part in ("env", "algo"):
            assert cell.config[part] == preset[part], f"{cell.id}: {part} differs from the default recipe"
        assert {k: v for k, v in cell.config["train"].items() if k not in run_only} == \
            {k: v for k, v in preset["train"].items() if k not in run_only}
        assert cell.config["train"]["total_samples"] == preset["train"]["total_samples"] == 10_000_000
