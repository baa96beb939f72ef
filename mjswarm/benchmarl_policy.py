"""BenchMARL's experiments on mjswarm tasks, and the policies they train as mjswarm's evaluation plays them.

``experiment_config`` is BenchMARL's own experiment defaults with an agent-sample budget, one 100-step episode
per environment per on-policy batch, the CPU and resumable checkpoints; ``build_experiment`` its ``Experiment``
of an algorithm on ``MjswarmTask[TASK]`` with BenchMARL's MLP actor and critic (the occupancy grid off: its MLP
critics take the observations). A trained policy's weights (``experiment.policy.state_dict()``) come back with
``load_trained_policy`` as a ``BenchmarlPolicy``, which ``mjswarm.learn.evaluate`` and ``mjswarm-bench`` play.
``scripts/benchmarl_compare.py`` trains and scores them.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
import torch
from benchmarl.algorithms import IppoConfig, MappoConfig, MasacConfig
from benchmarl.experiment import Experiment, ExperimentConfig
from benchmarl.experiment.callback import Callback
from benchmarl.models.mlp import MlpConfig
from tensordict import TensorDict
from torchrl.envs.utils import ExplorationType, set_exploration_type

from mjswarm.benchmarl import MjswarmTask
from mjswarm.tasks import get_task
from mjswarm.torchrl import GROUP
from mjswarm.typedconfig import ConfigError

ALGORITHMS = {"mappo": MappoConfig, "ippo": IppoConfig, "masac": MasacConfig}
"""The BenchMARL algorithms mjswarm compares against, by name."""
ON_POLICY = {"mappo", "ippo"}


class BenchmarlPolicy:
    """A trained BenchMARL policy as mjswarm's evaluation plays policies (``act`` on an ``Observation``)."""

    def __init__(self, module: Any, input_size: int | None = None) -> None:
        self.module = module
        self.input_size = input_size
        """Features per rover the policy was trained on (None: not checked)."""

    def act(self, obs: Any, deterministic: bool = True) -> np.ndarray:
        inputs = torch.as_tensor(obs.policy_input(), dtype=torch.float32)
        if self.input_size is not None and inputs.shape[-1] != self.input_size:
            raise ConfigError(f"the BenchMARL policy reads {self.input_size} features per rover; this environment's "
                              f"observation has {inputs.shape[-1]} (its env.features or LIDAR differ)")
        td = TensorDict({GROUP: TensorDict({"observation": inputs}, batch_size=inputs.shape[:2])},
                        batch_size=inputs.shape[:1])
        mode = ExplorationType.DETERMINISTIC if deterministic else ExplorationType.RANDOM
        with torch.no_grad(), set_exploration_type(mode):
            return self.module(td).get((GROUP, "action")).numpy().astype(np.float64)


class CheckpointedExperiment(Experiment):
    """BenchMARL's ``Experiment`` whose checkpoint is written whole before the older ones go. BenchMARL's own
    deletes the previous checkpoint before it writes the next (a kill mid-write lost the run) and forgets the one
    a resumed run started from (off-policy, each resume left an 8 GB replay buffer on the disk)."""

    def _save_experiment(self) -> None:
        folder = self.folder_name / "checkpoints"
        folder.mkdir(parents=False, exist_ok=True)
        final = folder / f"checkpoint_{self.total_frames}.pt"
        partial = final.with_suffix(".partial")
        torch.save(self.state_dict(), partial)
        partial.replace(final)
        for older in folder.glob("checkpoint_*.pt"):
            if older != final:
                older.unlink()


class ReturnCurve(Callback):
    """BenchMARL's mean episode return after every collected batch (what its progress line prints) against the
    frames collected so far, kept in the experiment's checkpoints so that a resumed training's curve is whole."""

    KEY = "mjswarm_return_curve"

    def __init__(self) -> None:
        super().__init__()
        self.rows: list[tuple[int, float | None]] = []
        """(frames collected, mean return; None before any episode ended)."""

    def on_batch_collected(self, batch: Any) -> None:
        value = float(self.experiment.mean_return)
        self.rows.append((int(self.experiment.total_frames), value if np.isfinite(value) else None))

    def on_state_dict(self, state_dict: dict[str, Any]) -> None:
        state_dict[self.KEY] = list(self.rows)

    def on_load_state_dict(self, state_dict: dict[str, Any]) -> None:
        self.rows = [tuple(row) for row in state_dict.get(self.KEY, [])]


def latest_checkpoint(folder: Path) -> Path | None:
    """The newest BenchMARL checkpoint under ``folder`` (FOLDER/EXPERIMENT/checkpoints/checkpoint_FRAMES.pt)."""
    found = sorted(folder.glob("*/checkpoints/checkpoint_*.pt"), key=lambda p: int(p.stem.rsplit("_", 1)[1]))
    return found[-1] if found else None


def experiment_config(task: str, algorithm: str, samples: int, envs: int, folder: Path,
                      checkpoint_batches: int) -> ExperimentConfig:
    """BenchMARL's experiment defaults with the budget, the CPU, checkpoints every ``checkpoint_batches`` batches
    under ``folder`` (restoring the newest there) and the batch: one episode per environment on-policy, BenchMARL's
    own off-policy (rounded down to whole steps of the ``envs`` environments)."""
    env_cfg = get_task(task).env_config()
    frames = max(1, samples // env_cfg.num_agents)  # BenchMARL counts env steps of the whole swarm
    config = ExperimentConfig.get_from_yaml()
    config.sampling_device = config.train_device = config.buffer_device = "cpu"
    config.max_n_frames = frames
    if algorithm in ON_POLICY:  # one episode per environment per batch
        per_batch = min(envs * env_cfg.max_steps, frames)
        config.on_policy_collected_frames_per_batch = per_batch
        config.on_policy_n_envs_per_worker = envs
        config.on_policy_minibatch_size = min(config.on_policy_minibatch_size, per_batch)
    else:  # BenchMARL's own batch (6,000 frames between its 1,000 optimiser steps), whole steps of the envs
        per_batch = min(max(envs, config.off_policy_collected_frames_per_batch // envs * envs), frames)
        config.off_policy_collected_frames_per_batch = per_batch
        config.off_policy_n_envs_per_worker = envs
    config.evaluation = False  # scored under the task's protocol instead
    config.loggers = []
    config.create_json = False
    config.checkpoint_interval = per_batch * checkpoint_batches
    config.checkpoint_at_end = False
    config.keep_checkpoints_num = None  # CheckpointedExperiment keeps the newest
    folder.mkdir(parents=True, exist_ok=True)
    config.save_folder = str(folder)
    restore = latest_checkpoint(folder)
    if restore is not None:
        config.restore_file = str(restore)
    return config


def build_experiment(task: str, algorithm: str, seed: int, config: ExperimentConfig,
                     callbacks: list[Callback] | None = None) -> Experiment:
    """BenchMARL's experiment of ``algorithm`` on ``task`` with its yaml configs (MLP actor and critic)."""
    if algorithm not in ALGORITHMS:
        raise ConfigError(f"BenchMARL algorithm {algorithm!r}: expected one of {', '.join(ALGORITHMS)}")
    return CheckpointedExperiment(
        task=MjswarmTask[task.upper()].get_task({"occupancy_grid": False}),
        algorithm_config=ALGORITHMS[algorithm].get_from_yaml(), model_config=MlpConfig.get_from_yaml(),
        critic_model_config=MlpConfig.get_from_yaml(), seed=seed, config=config, callbacks=callbacks)


def load_trained_policy(task: str, algorithm: str, policy_file: Path, folder: Path) -> BenchmarlPolicy:
    """A policy trained on ``task`` whose weights were saved to ``policy_file``, in a fresh BenchMARL experiment of
    the same configs (built in ``folder``, never trained); the weights load with ``weights_only=True``."""
    experiment = build_experiment(task, algorithm, 0, experiment_config(task, algorithm, 1, 1, folder, 1))
    experiment.policy.load_state_dict(torch.load(policy_file, weights_only=True))
    return BenchmarlPolicy(experiment.policy, int(experiment.observation_spec[GROUP, "observation"].shape[-1]))
