"""Actor and critics, all shared by every rover.

Every critic takes the same batch - ``own [B, N, D]`` (each rover's policy input: its LIDAR, then
``env.features``), ``positions [B, N, 2]`` and the shared
``grid [B, 3, H, W]`` (uint8, or None for IPPO) - and returns values ``[B, N]``, where B counts
env steps. That lets the thesis's per-agent CNN and the cheaper shared-trunk critic be swapped
without the PPO update knowing which one runs.
"""

from __future__ import annotations

import math

import numba
import numpy as np
import torch
import torch.nn.functional as F
from torch import nn

from mjswarm.config import PPOConfig

ACTIVATIONS = {"relu": nn.ReLU, "tanh": nn.Tanh}


def mlp(sizes: list[int], activation: str, last_activation: bool = False) -> nn.Sequential:
    layers: list[nn.Module] = []
    for i in range(len(sizes) - 1):
        layers.append(nn.Linear(sizes[i], sizes[i + 1]))
        if i < len(sizes) - 2 or last_activation:
            layers.append(ACTIVATIONS[activation]())
    return nn.Sequential(*layers)


def orthogonal_init(module: nn.Module, head: nn.Linear | None, head_gain: float) -> None:
    """Orthogonal weights (gain sqrt(2)) and zero biases; ``head`` gets ``head_gain``."""
    for m in module.modules():
        if isinstance(m, (nn.Linear, nn.Conv2d)):
            nn.init.orthogonal_(m.weight, math.sqrt(2))
            nn.init.zeros_(m.bias)
    if head is not None:
        nn.init.orthogonal_(head.weight, head_gain)
        nn.init.zeros_(head.bias)


def count_parameters(module: nn.Module) -> int:
    return sum(p.numel() for p in module.parameters())


def add_log_std(actor: nn.Module, cfg: PPOConfig) -> None:
    """The state-independent log-std of an actor's Gaussian: learned (algo.learn_log_std) or a fixed buffer."""
    log_std = torch.full((2,), 0.5 * math.log(cfg.action_var))
    if cfg.learn_log_std:
        actor.log_std = nn.Parameter(log_std)
    else:
        actor.register_buffer("log_std", log_std)


def gaussian(mean: torch.Tensor, log_std: torch.Tensor) -> torch.distributions.Normal:
    # no argument validation: a NaN mean must reach the loss check (NonFiniteLossError), not raise here
    return torch.distributions.Normal(mean, log_std.exp().expand_as(mean), validate_args=False)


class Actor(nn.Module):
    """Policy input (LIDAR, then features) -> mean of a diagonal Gaussian over (dx, dy), deployed as is."""

    def __init__(self, obs_dim: int, cfg: PPOConfig) -> None:
        super().__init__()
        self.net = mlp([obs_dim, *cfg.actor_hidden, 2], cfg.activation)
        add_log_std(self, cfg)
        if cfg.ortho_init:
            orthogonal_init(self.net, self.net[-1], 0.01)

    def forward(self, own: torch.Tensor) -> torch.Tensor:
        return self.net(own)

    def dist(self, own: torch.Tensor) -> torch.distributions.Normal:
        return gaussian(self.net(own), self.log_std)


class RecurrentActor(nn.Module):
    """An actor with memory: the MLP trunk (``algo.actor_hidden``) feeds a GRU cell of ``algo.actor_memory_size``
    units whose state, carried from step to step and zeroed where an episode starts, the Gaussian head reads.
    States are [..., N, H]: one per rover, so one policy still runs with any number of rovers."""

    def __init__(self, obs_dim: int, cfg: PPOConfig) -> None:
        super().__init__()
        self.memory_size = cfg.actor_memory_size
        self.trunk = mlp([obs_dim, *cfg.actor_hidden], cfg.activation, last_activation=True)
        self.gru = nn.GRU(cfg.actor_hidden[-1], self.memory_size)
        self.head = nn.Linear(self.memory_size, 2)
        add_log_std(self, cfg)
        if cfg.ortho_init:
            orthogonal_init(self.trunk, None, 1.0)
            orthogonal_init(self.head, self.head, 0.01)

    def initial_state(self, *batch: int) -> torch.Tensor:
        """Zero memory [*batch, H] (batch: environments and rovers)."""
        return torch.zeros(*batch, self.memory_size, device=self.head.weight.device)

    def carried(self, memory: torch.Tensor | None, elapsed: np.ndarray | None, num_agents: int) -> torch.Tensor:
        """The memory a step starts from: ``memory`` [E, N, H] carried over (zeros when there is none yet or the
        batch changed shape), zeroed in the environments whose episode starts (``Observation.elapsed`` == 0)."""
        if elapsed is None:
            raise ValueError("a recurrent actor needs Observation.elapsed to know where episodes start")
        if memory is None or memory.shape[:2] != (len(elapsed), num_agents):
            memory = self.initial_state(len(elapsed), num_agents)
        fresh = torch.as_tensor(elapsed == 0, device=memory.device)
        return memory * (~fresh).to(memory.dtype)[:, None, None]

    def step(self, own: torch.Tensor, state: torch.Tensor) -> tuple[torch.distributions.Normal, torch.Tensor]:
        """One step: own [..., N, D] and the state it starts from [..., N, H] -> (action distribution, next state)."""
        z = self.trunk(own)
        _, h = self.gru(z.reshape(1, -1, z.shape[-1]), state.reshape(1, -1, self.memory_size))
        h = h.reshape(state.shape)
        return gaussian(self.head(h), self.log_std), h

    def unroll(self, own: torch.Tensor, state: torch.Tensor, starts: torch.Tensor) -> torch.distributions.Normal:
        """A sequence: own [L, B, N, D] from the states [B, N, H] before its first step, memory zeroed at the
        steps where ``starts`` [L, B] (an episode's first observation; the first step's state is as given).
        One GRU call per stretch of steps in which no sequence starts an episode (episodes of a batch mostly
        start together, so a 16-step sequence is one or two calls, not 16)."""
        length, b, n = own.shape[:3]
        z = self.trunk(own).reshape(length, b * n, -1)
        h = state.reshape(1, b * n, self.memory_size)
        cuts = [0, *(t for t in range(1, length) if bool(starts[t].any())), length]
        out = []
        for lo, hi in zip(cuts, cuts[1:], strict=False):
            if lo > 0:
                h = h * (~starts[lo]).to(h.dtype).repeat_interleave(n)[None, :, None]
            seq, h = self.gru(z[lo:hi], h)
            out.append(seq)
        return gaussian(self.head(torch.cat(out).reshape(length, b, n, self.memory_size)), self.log_std)


def build_actor(cfg: PPOConfig, obs_dim: int) -> Actor | RecurrentActor:
    """The actor of ``algo.actor_memory``: a feed-forward MLP (none) or the GRU actor (gru)."""
    return RecurrentActor(obs_dim, cfg) if cfg.actor_memory == "gru" else Actor(obs_dim, cfg)


class LidarCritic(nn.Module):
    """IPPO: V(o) on the rover's own policy input (thesis: its LIDAR, 108-64-64-1)."""

    def __init__(self, obs_dim: int, cfg: PPOConfig) -> None:
        super().__init__()
        self.net = mlp([obs_dim, *cfg.lidar_critic_hidden, 1], cfg.activation)
        if cfg.ortho_init:
            orthogonal_init(self.net, self.net[-1], 1.0)

    def forward(self, own: torch.Tensor, positions: torch.Tensor, grid: torch.Tensor | None) -> torch.Tensor:
        return self.net(own).squeeze(-1)


def self_channel(
    positions: torch.Tensor, grid_hw: tuple[int, int], map_size: tuple[float, float], radius: float
) -> torch.Tensor:
    """[M, H, W] float: 1 on the cells a rover's disc overlaps (as ``sensing.occupancy.self_channel``)."""
    h, w = grid_hw
    cx, cy = map_size[0] / w, map_size[1] / h
    xs = torch.arange(w, device=positions.device, dtype=positions.dtype) * cx
    ys = torch.arange(h, device=positions.device, dtype=positions.dtype) * cy
    px, py = positions[:, 0, None], positions[:, 1, None]
    dx = torch.clamp(px, xs, xs + cx) - px  # nearest point of each column's span
    dy = torch.clamp(py, ys, ys + cy) - py
    return ((dy[:, :, None] ** 2 + dx[:, None, :] ** 2) < radius * radius).float()


class ThesisCNNCritic(nn.Module):
    """MAPPO critic of Table A.2: per agent-sample, a 4 x H x W tensor (agents, targets, rocks, self)
    through five 3x3 convs (16..256, stride 1, no padding, ReLU, max-pool kernel 1 stride 2), FC 100-30-1."""

    def __init__(
        self, grid_hw: tuple[int, int], map_size: tuple[float, float], rover_radius: float, cfg: PPOConfig
    ) -> None:
        super().__init__()
        self.grid_hw = grid_hw
        self.map_size = map_size
        self.rover_radius = rover_radius
        layers: list[nn.Module] = []
        c_in = 4
        for c_out in (16, 32, 64, 128, 256):
            layers += [nn.Conv2d(c_in, c_out, 3), nn.ReLU(), nn.MaxPool2d(kernel_size=1, stride=2)]
            c_in = c_out
        self.conv = nn.Sequential(*layers)
        with torch.no_grad():
            flat = self.conv(torch.zeros(1, 4, *grid_hw)).numel()
        self.fc = nn.Sequential(
            nn.Flatten(), nn.Linear(flat, 100), nn.ReLU(), nn.Linear(100, 30), nn.ReLU(), nn.Linear(30, 1)
        )
        if cfg.ortho_init:
            orthogonal_init(self, self.fc[-1], 1.0)

    def forward(self, own: torch.Tensor, positions: torch.Tensor, grid: torch.Tensor | None) -> torch.Tensor:
        b, n, _ = positions.shape
        shared = grid.float()[:, None].expand(b, n, *grid.shape[1:])  # [B, N, 3, H, W] view
        own = self_channel(positions.reshape(b * n, 2), self.grid_hw, self.map_size, self.rover_radius)
        x = torch.cat([shared.reshape(b * n, *grid.shape[1:]), own[:, None]], dim=1)  # the thesis tensor
        return self.fc(self.conv(x)).view(b, n)


class SharedGridCritic(nn.Module):
    """MAPPO critic that encodes the shared [3, H, W] grid once per env step.

    An average pool (``shared_critic_pool``) and a conv trunk (a patchify stem, then stride-2 3x3
    convs) turn the grid into a feature map and
    a global embedding; each rover then adds cheap agent-specific features: the feature-map cell
    under it (bilinear), its normalised position and, optionally, its own policy input.
    Conv work is per env step, not per agent.
    """

    def __init__(self, obs_dim: int, grid_hw: tuple[int, int], map_size: tuple[float, float], cfg: PPOConfig) -> None:
        super().__init__()
        self.map_size = map_size
        self.use_lidar = cfg.critic_agent_lidar
        self.pool = cfg.shared_critic_pool
        act = ACTIVATIONS[cfg.activation]
        layers: list[nn.Module] = []
        c_in = 3
        for i, c_out in enumerate(cfg.shared_critic_channels):
            if i == 0:  # patchify stem: kernel = stride, sees every cell once
                conv = nn.Conv2d(c_in, c_out, cfg.shared_critic_stem, stride=cfg.shared_critic_stem)
            else:
                conv = nn.Conv2d(c_in, c_out, 3, stride=2, padding=1)
            layers += [conv, act()]
            c_in = c_out
        self.trunk = nn.Sequential(*layers)
        with torch.no_grad():
            fmap = self.trunk(self._pooled(torch.zeros(1, 3, *grid_hw)))
        hid = cfg.shared_critic_hidden
        self.global_fc = nn.Sequential(nn.Flatten(), nn.Linear(fmap.numel(), hid), act())
        agent_in = c_in + 2 + (obs_dim if self.use_lidar else 0)
        self.agent_fc = nn.Sequential(nn.Linear(agent_in, hid), act())
        self.head = mlp([2 * hid, hid, 1], cfg.activation)
        if cfg.ortho_init:
            orthogonal_init(self, self.head[-1], 1.0)

    def _pooled(self, grid: torch.Tensor) -> torch.Tensor:
        return grid if self.pool == 1 else F.avg_pool2d(grid, self.pool, ceil_mode=True)

    def prepare_grid(self, grid: np.ndarray) -> np.ndarray:
        """The float32 input of the trunk from uint8 grids [B, 3, H, W]: pooled once, so that every
        epoch's forward pass skips the pooling (``forward`` takes either form). A tensor (a device-resident
        environment's grids) is pooled by torch where it lies."""
        p = self.pool
        if isinstance(grid, torch.Tensor):
            return self._pooled(grid.to(torch.float32))
        if p == 1:
            return grid.astype(np.float32)
        b, c, h, w = grid.shape
        hp, wp = -(-h // p), -(-w // p)
        if (hp * p, wp * p) != (h, w):  # ceil_mode: pad with empty cells, average over the cells inside
            return self._pooled(torch.from_numpy(grid.astype(np.float32))).numpy()
        out = np.empty((b, c, hp, wp), dtype=np.float32)
        _block_means(np.ascontiguousarray(grid, dtype=np.uint8), p, out)
        return out

    def forward(self, own: torch.Tensor, positions: torch.Tensor, grid: torch.Tensor | None) -> torch.Tensor:
        b, n, _ = positions.shape
        x = self._pooled(grid.float()) if grid.dtype == torch.uint8 else grid  # raw, or from prepare_grid
        # channels-last: oneDNN's layout for these small convolutions (half the time of NCHW, forward and back)
        fmap = self.trunk(x.contiguous(memory_format=torch.channels_last))  # [B, C, h, w], once per env step
        glob = self.global_fc(fmap)  # [B, hid]
        # grid row index grows with y, column with x; grid_sample wants (x, y) in [-1, 1]
        w, h = self.map_size
        uv = torch.stack([positions[..., 0] / w, positions[..., 1] / h], dim=-1)
        local = F.grid_sample(fmap, (2 * uv - 1)[:, :, None, :], align_corners=False).squeeze(-1)  # [B, C, N]
        feats = [local.transpose(1, 2), uv]
        if self.use_lidar:
            feats.append(own)
        agent = self.agent_fc(torch.cat(feats, dim=-1))  # [B, N, hid]
        # head(cat[glob, agent]): its first layer split by input, so the global half is computed once per env
        # step instead of once per rover (the same function and parameters, 1/3 less work per rover)
        first, hid = self.head[0], glob.shape[-1]
        h = F.linear(agent, first.weight[:, hid:]) + F.linear(glob, first.weight[:, :hid], first.bias)[:, None]
        return self.head[1:](h).squeeze(-1)


@numba.njit(cache=True)
def _block_means(grid, p, out):
    """out[b, c, i, j] = mean of grid's p x p block (i, j): the block's p rows summed into one row in memory
    order, then p cells of that row, then one float32 division (~3x NumPy's strided adds)."""
    scale = np.float32(p * p)
    w = grid.shape[3]
    row = np.empty(w, dtype=np.int32)
    for b in range(grid.shape[0]):
        for c in range(grid.shape[1]):
            for i in range(out.shape[2]):
                for x in range(w):
                    row[x] = grid[b, c, i * p, x]
                for y in range(i * p + 1, i * p + p):
                    for x in range(w):
                        row[x] += grid[b, c, y, x]
                for j in range(out.shape[3]):
                    total = 0
                    for x in range(j * p, j * p + p):
                        total += row[x]
                    out[b, c, i, j] = np.float32(total) / scale


def build_critic(
    cfg: PPOConfig, obs_dim: int, grid_hw: tuple[int, int] | None, map_size: tuple[float, float], rover_radius: float
) -> nn.Module:
    if cfg.name == "ippo":
        return LidarCritic(obs_dim, cfg)
    if grid_hw is None:
        raise ValueError("algo.name=mappo needs the occupancy grid (env.occupancy_grid=true)")
    if cfg.critic == "per_agent":
        return ThesisCNNCritic(grid_hw, map_size, rover_radius, cfg)
    return SharedGridCritic(obs_dim, grid_hw, map_size, cfg)
