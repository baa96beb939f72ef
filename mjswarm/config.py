"""The whole configuration of a run: ``env``, ``algo`` and ``train`` sections.

``load_config(path, overrides)`` reads YAML (``base:`` files merged underneath; a packaged preset
name such as ``quick`` or ``mujoco/slide`` where no such file exists), applies dotted ``--set``
overrides, builds the typed sections and validates them before any work.

The ``env`` section is the environment's (``mjswarm/envs/config.py``); the ``algo`` and ``train``
sections, the learner's, live here: defaults are the *better* learner (``configs/default.yaml``);
``configs/thesis/*.yaml`` switch every improvement off to get Algorithm 1 of the thesis exactly.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Literal, Protocol

import yaml

from mjswarm.envs.config import EnvConfig
from mjswarm.resources import resolve_config
from mjswarm.typedconfig import (
    ConfigError,
    from_dict,
    load_yaml,
    merge,
    parse_overrides,
    require,
    tagged,
    to_dict,
    validate_tree,
)

__all__ = ["LEARNER_CONFIGS", "Config", "ConfigError", "LearnerSettings", "PPOConfig", "TrainConfig", "load_config",
           "config_from_dict", "save_config"]

MAX_WIDTH = 4096
"""Largest layer width or channel count a config may ask for."""


class LearnerSettings(Protocol):
    """What every learner's config section (``algo``) offers the trainer: its registered name, range checks, the
    checks that need the environment, and how many env steps one iteration collects."""

    name: str

    def validate(self) -> None: ...

    def check_env(self, env: EnvConfig) -> None: ...

    def rollout_steps(self, env: EnvConfig) -> int: ...


@dataclass
class PPOConfig:
    """MAPPO / IPPO learner settings (PPO-clip, shared actor and critic for all rovers)."""

    name: Literal["ippo", "mappo"] = "mappo"
    """ippo: critic on the rover's own LIDAR; mappo: critic on the global occupancy grid."""
    critic: Literal["shared", "per_agent"] = "shared"
    """mappo only. shared: conv trunk once per env step on the shared [3, H, W] grid, combined with
    each rover's features; per_agent: the thesis CNN (Table A.2) on a 4-channel tensor per agent-sample."""
    actor_hidden: tuple[int, ...] = (64, 64)
    """Hidden layer sizes of the actor MLP (thesis: 108-64-64-2)."""
    actor_memory: Literal["none", "gru"] = "none"
    """none: the actor sees the current step only; gru: its MLP feeds a GRU whose state carries over the episode
    (reset at each episode start), trained by truncated backpropagation through time (algo.bptt_steps)."""
    actor_memory_size: int = 64
    """gru: units of the actor's recurrent state."""
    bptt_steps: int = 16
    """gru: length of the sequences the update cuts each environment's rollout into (the last may be shorter);
    a sequence starts from the memory the rollout had there and resets it where an episode starts inside it."""
    lidar_critic_hidden: tuple[int, ...] = (64, 64)
    """Hidden layer sizes of the IPPO LIDAR critic MLP."""
    activation: Literal["relu", "tanh"] = "relu"
    """Hidden activation of the MLPs (thesis: ReLU)."""
    shared_critic_channels: tuple[int, ...] = (16, 32, 64)
    """shared critic: channels of its conv trunk (the first layer is the stem, then 3x3 stride-2 convs)."""
    shared_critic_pool: int = 1
    """shared critic: average-pool the grid by this factor first (5: a 100 x 100 grid becomes 20 x 20 cells
    holding the occupied fraction of 5 x 5 m); 1: the full grid."""
    shared_critic_stem: int = 4
    """shared critic: kernel size and stride of the first conv (4: a 100 x 100 grid becomes 25 x 25)."""
    shared_critic_hidden: int = 256
    """shared critic: width of the global embedding and of the value head."""
    critic_agent_lidar: bool = True
    """shared critic: add the rover's own LIDAR to its agent-specific features."""
    action_var: float = 0.5
    """Variance of the Gaussian exploration noise (initial variance if learn_log_std)."""
    learn_log_std: bool = True
    """Learn a state-independent log-std per action dimension (thesis: fixed variance)."""
    action_var_final: float | None = None
    """Fixed variance only (learn_log_std false): the exploration variance goes linearly from action_var to this
    over train.total_samples, set before each iteration's rollout (None: constant)."""
    entropy_coef: float = 0.0
    """Weight of the policy-entropy bonus in the actor loss (thesis: none)."""
    gamma: float = 0.99
    """Discount factor."""
    advantage: Literal["gae", "rtg"] = "gae"
    """gae: generalised advantage estimation; rtg: rewards-to-go minus V (thesis)."""
    gae_lambda: float = 0.95
    """GAE lambda (gae only)."""
    bootstrap_truncation: bool = True
    """Bootstrap from V(final_obs) when an episode is truncated at the step limit (thesis: treat it as terminal)."""
    normalize_advantage: bool = True
    """z-score the advantages over the batch (thesis: yes)."""
    value_norm: bool = True
    """Critic predicts returns normalised by running mean/std (MAPPO's ValueNorm)."""
    ortho_init: bool = True
    """Orthogonal weight init (gain sqrt(2), 0.01 for the actor head, 1 for the value head); false: PyTorch default."""
    clip: float = 0.2
    """PPO clip epsilon: the ratio is clipped to [1 - clip, 1 + clip]."""
    epochs: int = 5
    """Passes over each batch (thesis: 5 updates on the full batch)."""
    minibatches: int = 1
    """Minibatches per epoch, split over env steps (1 = full batch, as in the thesis)."""
    actor_lr: float = 0.0005
    """Adam learning rate of the actor."""
    critic_lr: float = 0.001
    """Adam learning rate of the critic."""
    lr_anneal: bool = True
    """Decay both learning rates linearly to 0 over train.total_samples."""
    max_grad_norm: float = 10.0
    """Clip the global gradient norm of each network to this."""
    batch_size: int = 4800
    """Agent-samples collected per iteration (rollout steps = ceil(batch / (num_envs * num_agents)))."""
    full_episodes: bool = False
    """Round the rollout up to whole episodes (multiples of env.max_steps), as the thesis code does."""
    chunk_size: int = 4096
    """Agent-samples per forward/backward chunk; gradients are accumulated, so results equal the full batch. A
    memory bound for critics that see a grid per agent-sample (the thesis preset sets 256); a minibatch of the
    default (1,200) is one chunk, since every chunk costs a full set of kernel calls."""

    def validate(self) -> None:
        for name in ("actor_hidden", "lidar_critic_hidden", "shared_critic_channels"):
            sizes = list(getattr(self, name))
            require(len(sizes) >= 1, f"algo.{name}", "needs at least one layer")
            require(all(1 <= v <= MAX_WIDTH for v in sizes), f"algo.{name}",
                    f"sizes must lie in [1, {MAX_WIDTH}], got {sizes}")
        require(1 <= self.shared_critic_hidden <= MAX_WIDTH, "algo.shared_critic_hidden",
                f"must lie in [1, {MAX_WIDTH}], got {self.shared_critic_hidden}")
        require(1 <= self.actor_memory_size <= MAX_WIDTH, "algo.actor_memory_size",
                f"must lie in [1, {MAX_WIDTH}], got {self.actor_memory_size}")
        require(self.bptt_steps >= 1, "algo.bptt_steps", f"must be >= 1, got {self.bptt_steps}")
        require(self.shared_critic_pool >= 1, "algo.shared_critic_pool", f"must be >= 1, got {self.shared_critic_pool}")
        require(self.shared_critic_stem >= 1, "algo.shared_critic_stem", "must be >= 1")
        require(self.action_var > 0, "algo.action_var", f"must be > 0, got {self.action_var}")
        if self.action_var_final is not None:
            require(self.action_var_final > 0, "algo.action_var_final", f"must be > 0, got {self.action_var_final}")
            require(not self.learn_log_std, "algo.action_var_final",
                    "anneals the fixed exploration variance; it needs algo.learn_log_std=false")
        require(self.entropy_coef >= 0, "algo.entropy_coef", f"must be >= 0, got {self.entropy_coef}")
        require(0 < self.gamma <= 1, "algo.gamma", f"must lie in (0, 1], got {self.gamma}")
        require(0 <= self.gae_lambda <= 1, "algo.gae_lambda", f"must lie in [0, 1], got {self.gae_lambda}")
        require(0 < self.clip < 1, "algo.clip", f"must lie in (0, 1), got {self.clip}")
        require(self.epochs >= 1, "algo.epochs", f"must be >= 1, got {self.epochs}")
        require(self.minibatches >= 1, "algo.minibatches", f"must be >= 1, got {self.minibatches}")
        require(0 < self.actor_lr <= 1, "algo.actor_lr", f"must lie in (0, 1], got {self.actor_lr}")
        require(0 < self.critic_lr <= 1, "algo.critic_lr", f"must lie in (0, 1], got {self.critic_lr}")
        require(self.max_grad_norm > 0, "algo.max_grad_norm", f"must be > 0, got {self.max_grad_norm}")
        require(self.batch_size >= 1, "algo.batch_size", f"must be >= 1, got {self.batch_size}")
        require(self.chunk_size >= 1, "algo.chunk_size", f"must be >= 1, got {self.chunk_size}")

    def check_env(self, env: EnvConfig) -> None:
        """Checks that need the environment section (called by Config.validate)."""
        require(
            self.name != "mappo" or env.occupancy_grid,
            "env.occupancy_grid",
            "algo.name=mappo needs the occupancy grid for its critic; set env.occupancy_grid=true or algo.name=ippo",
        )
        episode = env.num_agents * env.max_steps
        require(
            self.batch_size >= episode,
            "algo.batch_size",
            f"{self.batch_size} is smaller than one episode (env.num_agents x env.max_steps = {episode} agent-samples)",
        )
        steps = self.rollout_steps(env)
        require(
            steps >= self.minibatches,
            "algo.minibatches",
            f"{self.minibatches} minibatches need at least as many rollout steps, the batch gives {steps}",
        )
        if self.name == "mappo" and self.critic == "shared":
            w, h = env.grid_cells
            cells = min(-(-w // self.shared_critic_pool), -(-h // self.shared_critic_pool))
            require(
                self.shared_critic_stem <= cells,
                "algo.shared_critic_stem",
                f"{self.shared_critic_stem} is larger than the pooled grid ({cells} cells per side = env.grid_cells / "
                f"algo.shared_critic_pool); must lie in [1, {cells}]",
            )
        if self.name == "mappo" and self.critic == "per_agent":
            w, h = env.grid_cells
            size = min(w, h)
            for _ in range(5):
                size = (size - 2 + 1) // 2
            require(
                size >= 1, "env.grid_cells", f"the thesis CNN needs at least 94 x 94 cells, got {list(env.grid_cells)}"
            )

    def rollout_steps(self, env: EnvConfig) -> int:
        """Env steps per iteration for ``env``: enough to hold batch_size agent-samples."""
        per_step = env.num_envs * env.num_agents
        steps = -(-self.batch_size // per_step)
        if self.full_episodes:
            steps = -(-steps // env.max_steps) * env.max_steps
        return steps


LEARNER_CONFIGS: dict[str, type] = {"mappo": PPOConfig, "ippo": PPOConfig}
"""The ``algo`` section's dataclass for each ``algo.name``; the learners themselves (which import torch) are in
``mjswarm/learn/learners.py``, whose ``register_learner`` adds to both."""


@dataclass
class TrainConfig:
    """Run settings: budget, seed, device, outputs."""

    seed: int = 0
    """Seed of the environments and the networks."""
    device: Literal["cpu", "cuda", "auto"] = "auto"
    """Where the learner runs; auto picks CUDA when present."""
    torch_threads: int = 2
    """torch.set_num_threads for the learner (the reference machine has 2 cores)."""
    total_samples: int = 480_000
    """Training budget in agent-samples (an iteration collects about algo.batch_size)."""
    checkpoint_every: int = 10
    """Save checkpoints/last.pt every this many iterations (and at the end)."""
    max_worker_restarts: int = 3
    """A rollout worker (env.workers > 1) that dies is started again with fresh episodes and the iteration in
    flight is collected again; after this many restarts in a row without an iteration completing, the run stops
    with a clean error (its last checkpoint kept). 0: a dead worker stops the run."""
    log_every: int = 1
    """Write TensorBoard scalars every this many iterations (metrics.csv gets every iteration)."""
    out_dir: str = "runs"
    """Parent folder of run directories (mjswarm-train --out overrides the run directory itself)."""
    run_name: str | None = None
    """Name of the run directory under out_dir (None: <config stem>-<timestamp>)."""
    init_from: str | None = None
    """Fine-tuning: a checkpoint of another run (checkpoints/*.pt: actor, critic and value normaliser; or a
    policy file: the actor) whose networks this run starts from, with fresh optimisers and counters. None:
    freshly initialised networks. Ignored on --resume (the run's own checkpoint wins)."""
    final_eval_episodes: int = 0
    """After training, evaluate the deterministic policy on this many episodes and draw a trace PNG (0: skip)."""
    video_every: int = 0
    """Record an evaluation video RUN/videos/iter_<k>.mp4 (MuJoCo off-screen) every this many iterations (0: never)."""
    tensorboard: bool = True
    """Write TensorBoard event files."""
    progress: bool = True
    """Show a tqdm progress bar."""

    def validate(self) -> None:
        require(self.seed >= 0, "train.seed", f"must be >= 0, got {self.seed}")
        require(self.torch_threads >= 1, "train.torch_threads", f"must be >= 1, got {self.torch_threads}")
        require(self.total_samples >= 1, "train.total_samples", f"must be >= 1, got {self.total_samples}")
        require(self.checkpoint_every >= 1, "train.checkpoint_every", f"must be >= 1, got {self.checkpoint_every}")
        require(self.max_worker_restarts >= 0, "train.max_worker_restarts",
                f"must be >= 0 (0: a dead worker stops the run), got {self.max_worker_restarts}")
        require(self.log_every >= 1, "train.log_every", f"must be >= 1, got {self.log_every}")
        require(self.final_eval_episodes >= 0, "train.final_eval_episodes", "must be >= 0")
        require(self.video_every >= 0, "train.video_every", f"must be >= 0 (0: no videos), got {self.video_every}")



@dataclass
class Config:
    """A run: the environment, the learner and the training budget."""

    env: EnvConfig = field(default_factory=EnvConfig)
    """The swarm environment."""
    algo: LearnerSettings = tagged(LEARNER_CONFIGS, default="mappo")
    """The learner: ``algo.name`` picks it (``LEARNER_CONFIGS``) and the rest of the section is its config."""
    train: TrainConfig = field(default_factory=TrainConfig)
    """Budget, seed, device and outputs."""

    def validate(self) -> None:
        """Checks that span sections (each section validates itself first)."""
        self.algo.check_env(self.env)
        env_device = self.env.device.split(":")[0]
        require(self.env.device == "host" or self.train.device in ("auto", env_device), "train.device",
                f"must be where the environment's state is (env.device={self.env.device}: {env_device} or auto), "
                f"got {self.train.device}")


def config_from_dict(data: dict[str, Any], overrides: list[str] | None = None) -> Config:
    """Typed, validated config from plain data plus ``key.path=value`` overrides."""
    data = merge(data, parse_overrides(overrides))
    cfg = from_dict(Config, data)
    validate_tree(cfg)
    return cfg


def load_config(path: str | Path | None, overrides: list[str] | None = None) -> Config:
    """Read a YAML config - a file, or a packaged preset by name - (the defaults when ``path`` is None) and
    validate it."""
    data = load_yaml(resolve_config(path)) if path is not None else {}
    return config_from_dict(data, overrides)


def save_config(cfg: Config, path: str | Path) -> None:
    Path(path).write_text(yaml.safe_dump(to_dict(cfg), sort_keys=False))
