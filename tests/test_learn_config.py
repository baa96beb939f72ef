"""Config loading for the learner: every shipped config loads, bad input fails naming the field."""

from __future__ import annotations

from pathlib import Path

import pytest

from mjswarm.config import ConfigError, load_config

ROOT = Path(__file__).resolve().parents[1]
CONFIGS = sorted((ROOT / "configs").glob("*.yaml")) + sorted((ROOT / "configs" / "thesis").glob("*.yaml"))


@pytest.mark.parametrize("path", CONFIGS, ids=lambda p: str(p.relative_to(ROOT)))
def test_every_shipped_config_loads(path: Path):
    cfg = load_config(path)
    assert cfg.algo.batch_size >= cfg.env.num_agents * cfg.env.max_steps


def test_thesis_grid_covers_every_setting():
    names = {p.stem for p in (ROOT / "configs" / "thesis").glob("*.yaml")}
    for algo in ("ippo", "mappo"):
        for reward in ("local", "mixed", "global"):
            for layout in ("fixed", "rich"):
                cfg = load_config(ROOT / "configs" / "thesis" / f"{algo}_{reward}_{layout}.yaml")
                assert (cfg.algo.name, cfg.env.reward_type, cfg.env.layout.mode) == (algo, reward, layout)
        assert f"{algo}_global_3rovers" in names
        three = load_config(ROOT / "configs" / "thesis" / f"{algo}_global_3rovers.yaml")
        assert three.env.num_agents == 3 and three.env.reward_type == "global"


def test_thesis_preset_is_algorithm_1():
    cfg = load_config(ROOT / "configs" / "thesis" / "mappo_mixed_fixed.yaml")
    assert cfg.env.policy_dim == 108 and cfg.env.num_envs == 7  # LIDAR only
    a = cfg.algo
    assert a.entropy_coef == 0.0
    assert a.critic == "per_agent" and a.actor_hidden == (64, 64) and a.activation == "relu"
    assert a.action_var == 0.5 and not a.learn_log_std
    assert a.advantage == "rtg" and not a.bootstrap_truncation and a.normalize_advantage
    assert not a.value_norm and not a.ortho_init and not a.lr_anneal
    assert (a.clip, a.epochs, a.minibatches, a.actor_lr, a.critic_lr) == (0.2, 5, 1, 0.005, 0.005)
    assert (a.max_grad_norm, a.batch_size, a.gamma) == (10.0, 4800, 0.99)


@pytest.mark.parametrize(
    ("overrides", "field"),
    [
        (["algo.clipp=0.1"], "algo.clipp"),  # unknown key
        (["algo.epochs=two"], "algo.epochs"),  # wrong type
        (["algo.name=sac"], "algo.name"),
        (["algo.learn_log_std=3"], "algo.learn_log_std"),
        (["train.total_samples=-5"], "train.total_samples"),
        (["algo.clip=1.5"], "algo.clip"),
        (["env.occupancy_grid=false"], "env.occupancy_grid"),  # MAPPO without its grid
        (["algo.batch_size=500"], "algo.batch_size"),  # smaller than one episode (7 x 100)
        (["algo.minibatches=200", "env.num_envs=8"], "algo.minibatches"),
        (["algo.critic=per_agent", "env.grid_cells=[50,50]"], "env.grid_cells"),
        (["algo.entropy_coef=-0.1"], "algo.entropy_coef"),
        (["algo.shared_critic_pool=0"], "algo.shared_critic_pool"),
        (["algo.lidar_critic_hidden=[-4]"], "algo.lidar_critic_hidden"),
        (["algo.actor_hidden=[100000]"], "algo.actor_hidden"),
        (["algo.shared_critic_stem=1000"], "algo.shared_critic_stem"),
        (["algo.actor_lr=1.0e+30"], "algo.actor_lr"),
    ],
)
def test_bad_input_names_the_field(overrides: list[str], field: str):
    with pytest.raises(ConfigError, match=field.replace(".", r"\.")):
        load_config(ROOT / "configs" / "default.yaml", overrides)


def test_ippo_needs_no_grid():
    cfg = load_config(ROOT / "configs" / "default.yaml", ["algo.name=ippo", "env.occupancy_grid=false"])
    assert cfg.algo.name == "ippo"
