"""mjswarm's named tasks as a BenchMARL task family, so that BenchMARL's own experiments train on them.

    from benchmarl.algorithms import MappoConfig
    from benchmarl.experiment import Experiment, ExperimentConfig
    from benchmarl.models.mlp import MlpConfig
    from mjswarm.benchmarl import MjswarmTask

    task = MjswarmTask.THESIS_RICH.get_from_yaml()          # mjswarm/configs/benchmarl/thesis_rich.yaml
    Experiment(task=task, algorithm_config=MappoConfig.get_from_yaml(), model_config=MlpConfig.get_from_yaml(),
               critic_model_config=MlpConfig.get_from_yaml(), seed=0, config=ExperimentConfig.get_from_yaml()).run()

Each enum member is a task of ``mjswarm-tasks`` (its environment: rovers, backend, scenario, layouts); its
config (the yaml, or ``get_task(config={...})``) holds ``EnvConfig`` fields over the task's environment (e.g.
``max_steps``, ``mujoco: {rover: diffdrive}``). Environments are ``mjswarm.torchrl``'s native batched one (the
experiment's ``num_envs`` swarms in one ``EnvBase``), continuous actions only, one group ``"rover"``, the critic's
occupancy grid as the state where the task computes one.
"""

from __future__ import annotations

import copy
from collections.abc import Callable
from typing import Any

from benchmarl.environments.common import Task, TaskClass
from torchrl.data import Composite
from torchrl.envs import EnvBase

from mjswarm.resources import data_path
from mjswarm.torchrl import GROUP, make_torchrl_env
from mjswarm.typedconfig import load_yaml

__all__ = ["MjswarmTask", "MjswarmTaskClass"]


class MjswarmTaskClass(TaskClass):
    """How BenchMARL builds and reads one mjswarm task."""

    def get_env_fun(self, num_envs: int, continuous_actions: bool, seed: int | None, device: Any
                    ) -> Callable[[], EnvBase]:
        if not continuous_actions:
            raise ValueError("mjswarm tasks have continuous guidance actions only (continuous_actions=True)")
        config = copy.deepcopy(self.config)
        task = self.name.lower()

        def make() -> EnvBase:
            env = make_torchrl_env(task=task, num_envs=num_envs, device=device, **config)
            if seed is not None:
                env.set_seed(seed)
            return env

        return make

    def supports_continuous_actions(self) -> bool:
        return True

    def supports_discrete_actions(self) -> bool:
        return False

    def has_render(self, env: EnvBase) -> bool:
        return False  # videos: mjswarm-render

    def max_steps(self, env: EnvBase) -> int:
        return int(env.cfg.max_steps)

    def group_map(self, env: EnvBase) -> dict[str, list[str]]:
        return {GROUP: [f"rover_{i}" for i in range(env.cfg.num_agents)]}

    def observation_spec(self, env: EnvBase) -> Composite:
        spec = env.full_observation_spec_unbatched.clone()
        if "state" in spec.keys():
            del spec["state"]
        return spec

    def state_spec(self, env: EnvBase) -> Composite | None:
        spec = env.full_observation_spec_unbatched
        return Composite({"state": spec["state"].clone()}) if "state" in spec.keys() else None

    def info_spec(self, env: EnvBase) -> Composite | None:
        return None

    def action_spec(self, env: EnvBase) -> Composite:
        return env.full_action_spec_unbatched

    def action_mask_spec(self, env: EnvBase) -> Composite | None:
        return None

    @staticmethod
    def env_name() -> str:
        return "mjswarm"


class MjswarmTask(Task):
    """mjswarm's named tasks (``mjswarm-tasks``); a test checks that every one is here."""

    THESIS_FIXED = None
    THESIS_RICH = None
    THESIS_RICH_MUJOCO_SLIDE = None
    THESIS_RICH_MUJOCO_DIFFDRIVE = None
    THESIS_RICH_MUJOCO_TERRAIN = None
    SCALABILITY = None
    COVERAGE = None

    @staticmethod
    def associated_class() -> type[MjswarmTaskClass]:
        return MjswarmTaskClass

    def get_from_yaml(self, path: str | None = None) -> MjswarmTaskClass:
        """The task with the config of ``path`` (default: the packaged mjswarm/configs/benchmarl/<task>.yaml; the
        yaml holds EnvConfig fields over the task's environment, ``{}`` for none)."""
        file = data_path("configs", "benchmarl", f"{self.name.lower()}.yaml") if path is None else path
        return self.get_task(load_yaml(file) or {})
