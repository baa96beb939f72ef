"""The learner seam: the registry's two halves agree, and a toy learner registered here (its own config section,
collect / update, checkpoint state and exported actor) trains, resumes and evaluates through the real tools."""

from __future__ import annotations

import csv
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any, ClassVar, Literal

import numpy as np
import pytest
import torch
from helpers import TINY_RUN
from torch import nn

from mjswarm.cli import eval as eval_cli
from mjswarm.cli import train as train_cli
from mjswarm.config import LEARNER_CONFIGS, ConfigError, load_config
from mjswarm.envs.config import EnvConfig
from mjswarm.envs.core import Observation, SwarmEnv
from mjswarm.learn.learners import LEARNERS, learner_type, register_learner
from mjswarm.learn.policy import load_policy
from mjswarm.typedconfig import require


@dataclass
class ToyConfig:
    """REINFORCE with a linear Gaussian policy and a running-mean baseline: the smallest learner there is."""

    name: Literal["toy"] = "toy"
    """Its registered name."""
    lr: float = 0.01
    """SGD learning rate."""
    batch_size: int = 700
    """Agent-samples collected per iteration."""

    def validate(self) -> None:
        require(self.lr > 0, "algo.lr", f"must be > 0, got {self.lr}")

    def check_env(self, env: EnvConfig) -> None:
        pass

    def rollout_steps(self, env: EnvConfig) -> int:
        return -(-self.batch_size // (env.num_envs * env.num_agents))


class LinearActor(nn.Module):
    def __init__(self, obs_dim: int) -> None:
        super().__init__()
        self.mean = nn.Linear(obs_dim, 2)
        self.log_std = nn.Parameter(torch.full((2,), -0.5))

    def dist(self, x: torch.Tensor) -> torch.distributions.Normal:
        return torch.distributions.Normal(self.mean(x), self.log_std.exp())


class ToyLearner:
    update_stats: ClassVar[tuple[str, ...]] = ("loss", "baseline")

    def __init__(self, cfg: ToyConfig, env_cfg: EnvConfig, device: torch.device | str = "cpu", seed: int = 0) -> None:
        torch.manual_seed(seed)
        self.cfg = cfg
        self.actor = self.build_actor(cfg, env_cfg)
        self.opt = torch.optim.SGD(self.actor.parameters(), lr=cfg.lr)
        self.baseline = torch.zeros(())
        self.gen = torch.Generator().manual_seed(seed + 1)

    @staticmethod
    def build_actor(cfg: ToyConfig, env_cfg: EnvConfig) -> nn.Module:
        return LinearActor(env_cfg.policy_dim)

    def set_progress(self, fraction_done: float) -> None:
        pass

    def collect(self, env: SwarmEnv, obs: Observation, steps: int) -> tuple[Any, Observation, list[dict]]:
        inputs, actions, rewards, episodes = [], [], [], []
        for _ in range(steps):
            x = torch.as_tensor(obs.policy_input())
            with torch.no_grad():
                dist = self.actor.dist(x)
                a = dist.mean + dist.stddev * torch.randn(dist.mean.shape, generator=self.gen)
            res = env.step(a.numpy())
            inputs.append(x)
            actions.append(a)
            rewards.append(torch.as_tensor(res.rewards))
            ep = res.info["episode"]
            if ep is not None:
                episodes += [{k: float(v[e]) for k, v in ep.items() if k != "done"} for e in np.flatnonzero(ep["done"])]
            obs = res.obs
        return (torch.stack(inputs), torch.stack(actions), torch.stack(rewards)), obs, episodes

    def update(self, batch: Any) -> dict[str, float]:
        inputs, actions, rewards = batch
        returns = rewards.flip(0).cumsum(0).flip(0)  # undiscounted reward-to-go within the batch
        advantage = returns - self.baseline
        loss = -(self.actor.dist(inputs).log_prob(actions).sum(-1) * advantage).mean()
        self.opt.zero_grad()
        loss.backward()
        self.opt.step()
        self.baseline = 0.9 * self.baseline + 0.1 * returns.mean()
        return {"loss": loss.item(), "baseline": self.baseline.item()}

    def init_from(self, data: dict[str, Any]) -> None:
        self.actor.load_state_dict(data["actor"] if "actor" in data else data["learner"]["actor"])

    def state_dict(self) -> dict[str, Any]:
        return {"actor": self.actor.state_dict(), "opt": self.opt.state_dict(), "baseline": self.baseline,
                "gen": self.gen.get_state()}

    def load_state_dict(self, state: dict[str, Any]) -> None:
        self.actor.load_state_dict(state["actor"])
        self.opt.load_state_dict(state["opt"])
        self.baseline = state["baseline"]
        self.gen.set_state(state["gen"])


@pytest.fixture
def toy() -> Iterator[None]:
    """The toy learner registered for one test; the registries (which Config reads in place) are restored after."""
    saved = dict(LEARNERS), dict(LEARNER_CONFIGS)
    register_learner("toy", ToyConfig, ToyLearner)
    yield
    for registry, old in zip((LEARNERS, LEARNER_CONFIGS), saved, strict=True):
        registry.clear()
        registry.update(old)


def test_every_learner_has_its_config_section() -> None:
    assert set(LEARNERS) == set(LEARNER_CONFIGS)
    for name, config in LEARNER_CONFIGS.items():
        cfg = load_config(None, [f"algo.name={name}", "env.occupancy_grid=true"])
        assert isinstance(cfg.algo, config) and cfg.algo.name == name
        assert learner_type(name).update_stats, name


def test_an_unknown_learner_fails_naming_the_registered_ones() -> None:
    with pytest.raises(ConfigError, match=r"algo\.name: 'sac' is not one of \['ippo', 'mappo'\]"):
        load_config(None, ["algo.name=sac"])
    with pytest.raises(ValueError, match="registered already"):
        register_learner("mappo", ToyConfig, ToyLearner)
    with pytest.raises(ValueError, match="must default to 'other'"):
        register_learner("other", ToyConfig, ToyLearner)


def test_a_registered_learner_reads_its_own_section(toy: None) -> None:
    cfg = load_config(None, ["algo.name=toy", "algo.lr=0.5"])
    assert isinstance(cfg.algo, ToyConfig) and cfg.algo.lr == 0.5
    with pytest.raises(ConfigError, match="unknown config key 'algo.clip'"):  # PPO's keys are not the toy's
        load_config(None, ["algo.name=toy", "algo.clip=0.1"])
    with pytest.raises(ConfigError, match="algo.lr: must be > 0"):
        load_config(None, ["algo.name=toy", "algo.lr=0"])


def test_a_toy_learner_trains_resumes_and_evaluates_through_the_tools(toy: None, tmp_path: Path) -> None:
    out, config = tmp_path / "toy", tmp_path / "toy.yaml"
    config.write_text("algo: {name: toy, lr: 0.001}\nenv: {occupancy_grid: false}\n")
    args = ["--config", str(config), "--out", str(out), "--set", *TINY_RUN, "train.checkpoint_every=1",
            "train.total_samples=240", "train.tensorboard=false"]
    with pytest.MonkeyPatch.context() as mp:
        mp.chdir(tmp_path)
        assert train_cli.main(args) == 0
        with open(out / "metrics.csv", newline="") as f:
            rows = list(csv.DictReader(f))
        assert [r["iteration"] for r in rows] == ["1", "2"]
        assert "loss" in rows[0] and "baseline" in rows[0] and "actor_loss" not in rows[0]
        # more budget on --resume continues the run from its checkpoint with the toy's own state
        assert train_cli.main(["--resume", str(out), "--set", "train.total_samples=360"]) == 0
        with open(out / "metrics.csv", newline="") as f:
            assert [r["iteration"] for r in csv.DictReader(f)] == ["1", "2", "3"]
        policy = load_policy(out / "policy.pt")
        assert isinstance(policy.actor, LinearActor)
        assert eval_cli.main([str(out / "policy.pt"), "--episodes", "2", "--json", str(tmp_path / "eval.json")]) == 0
    assert (tmp_path / "eval.json").is_file()
