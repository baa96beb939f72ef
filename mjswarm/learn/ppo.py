"""MAPPO / IPPO with PPO-clip, top to bottom: collect, estimate advantages, update.

One actor and one critic are shared by all rovers, and every rover's experience goes into one
buffer (the thesis's experience-based parallelisation). IPPO and MAPPO differ only in what the
critic sees (``networks.build_critic``). Every improvement over Algorithm 1 is an
``PPOConfig`` switch; the thesis preset turns them all off.
"""

from __future__ import annotations

import math
from typing import Any, ClassVar

import numpy as np
import torch
from torch import nn

from mjswarm.arrays import namespace, to_host
from mjswarm.config import PPOConfig
from mjswarm.envs.config import EnvConfig
from mjswarm.envs.core import Observation, SwarmEnv
from mjswarm.learn.buffer import RolloutBuffer, gae, rewards_to_go
from mjswarm.learn.checkpoint import POLICY_FORMAT
from mjswarm.learn.networks import Actor, RecurrentActor, build_actor, build_critic
from mjswarm.learn.normalizer import ValueNormalizer


class NonFiniteLossError(RuntimeError):
    """A loss or gradient became NaN / inf; the update was not applied."""


def clipped_surrogate(log_ratio: torch.Tensor, adv: torch.Tensor, clip: float) -> tuple[torch.Tensor, torch.Tensor]:
    """PPO-clip: min(ratio * A, clip(ratio, 1 - eps, 1 + eps) * A), and the ratio."""
    ratio = log_ratio.exp()
    return torch.min(ratio * adv, torch.clamp(ratio, 1 - clip, 1 + clip) * adv), ratio


def resolve_device(name: str) -> torch.device:
    if name == "auto":
        return torch.device("cuda" if torch.cuda.is_available() else "cpu")
    if name == "cuda" and not torch.cuda.is_available():
        raise RuntimeError("train.device=cuda but no CUDA device is available (use cpu or auto)")
    return torch.device(name)


class PPO:
    """Networks, optimisers, value normaliser and sampling RNG of one MAPPO / IPPO learner (the ``Learner`` of
    ``mjswarm/learn/learners.py``)."""

    update_stats: ClassVar[tuple[str, ...]] = (
        "actor_loss", "critic_loss", "approx_kl", "clip_frac", "explained_variance", "action_std", "actor_lr")

    def __init__(self, cfg: PPOConfig, env_cfg: EnvConfig, device: torch.device | str = "cpu", seed: int = 0) -> None:
        self.cfg = cfg
        self.device = torch.device(device)
        torch.manual_seed(seed)
        grid_hw = (env_cfg.grid_cells[1], env_cfg.grid_cells[0]) if env_cfg.occupancy_grid else None
        self.uses_grid = cfg.name == "mappo"
        self.actor = self.build_actor(cfg, env_cfg).to(self.device)
        self.recurrent = isinstance(self.actor, RecurrentActor)
        self.memory: torch.Tensor | None = None
        """recurrent: the actor's memory after the last step collected [E, N, H], carried into the next iteration."""
        self.memory_in: torch.Tensor | None = None
        """recurrent: the memory the last ``act`` started from (what the rollout buffer stores)."""
        map_size = tuple(float(v) for v in env_cfg.layout.map_size)
        self.critic = build_critic(cfg, env_cfg.policy_dim, grid_hw, map_size, env_cfg.rover_radius).to(self.device)
        # fused: one kernel per step for all of a network's parameters, not a dozen small ops per tensor
        self.actor_opt = torch.optim.Adam(self.actor.parameters(), lr=cfg.actor_lr, fused=True)
        self.critic_opt = torch.optim.Adam(self.critic.parameters(), lr=cfg.critic_lr, fused=True)
        self.value_norm = ValueNormalizer(cfg.value_norm)
        self.gen = torch.Generator(device="cpu").manual_seed(seed + 1)
        self.np_rng = np.random.default_rng(seed + 2)

    @staticmethod
    def build_actor(cfg: PPOConfig, env_cfg: EnvConfig) -> Actor | RecurrentActor:
        return build_actor(cfg, env_cfg.policy_dim)

    # ------------------------------------------------------------------ acting
    def _t(self, x: np.ndarray) -> torch.Tensor:
        return torch.as_tensor(x, device=self.device)

    def _prepared(self, grid: np.ndarray) -> np.ndarray:
        # to float32 in NumPy (torch's CPU conversion into a fresh tensor was ~10x slower here), pooled once
        prepare = getattr(self.critic, "prepare_grid", None)
        if prepare is not None:
            return prepare(grid)
        xp = namespace(grid)
        return xp.astype(grid, xp.float32)

    def _grid(self, grid: np.ndarray) -> torch.Tensor:
        return self._t(self._prepared(grid))

    @torch.inference_mode()
    def act(self, obs: Observation, deterministic: bool = False) -> tuple[np.ndarray, np.ndarray]:
        """Actions [E, N, 2] and their log-probabilities [E, N] under the current policy (a recurrent actor
        steps its memory)."""
        own = self._t(obs.policy_input())
        if self.recurrent:
            self.memory_in = self.actor.carried(self.memory, obs.elapsed, own.shape[1])
            dist, self.memory = self.actor.step(own, self.memory_in)
        else:
            dist = self.actor.dist(own)
        if deterministic:
            action = dist.mean
        else:
            noise = torch.randn(dist.mean.shape, generator=self.gen).to(self.device)
            action = dist.mean + dist.stddev * noise
        logp = dist.log_prob(action).sum(-1)
        if isinstance(obs.lidar, torch.Tensor):  # a device-resident environment: the actions stay on the device
            return action, logp
        return action.cpu().numpy(), logp.cpu().numpy()

    @torch.inference_mode()
    def values(self, own: np.ndarray, positions: np.ndarray, grid: np.ndarray | None) -> np.ndarray:
        """V [B, N] in return units for B env steps, computed in chunks; ``grid`` raw (uint8) or prepared."""
        b, n = own.shape[:2]
        step = max(1, self.cfg.chunk_size // n)
        on_device = isinstance(own, torch.Tensor)  # the values stay in the buffer's library
        out = []
        for s in range(0, b, step):
            g = None
            if grid is not None and self.uses_grid:
                prepared = grid.dtype in (np.float32, torch.float32)
                g = self._t(grid[s : s + step]) if prepared else self._grid(grid[s : s + step])
            v = self.critic(self._t(own[s : s + step]), self._t(positions[s : s + step]), g)
            v = self.value_norm.denormalize(v)
            out.append(v if on_device else v.cpu().numpy())
        xp = namespace(out[0])
        return xp.astype(xp.concat(out), xp.float32)

    # ------------------------------------------------------------------ collection
    def collect(self, env: SwarmEnv, obs: Observation, steps: int) -> tuple[RolloutBuffer, Observation, list[dict]]:
        """Run the stochastic policy for ``steps`` env steps; returns (buffer, next obs, finished episodes)."""
        grid_shape = env.grid_shape if self.uses_grid else None
        memory_size = self.actor.memory_size if self.recurrent else 0
        device = getattr(env, "device", None)  # a device-resident environment's buffer lives beside it
        buf = RolloutBuffer(steps, env.num_envs, env.num_agents, env.cfg.policy_dim, grid_shape, memory_size, device)
        episodes: list[dict] = []
        for _ in range(steps):
            actions, logp = self.act(obs)
            res = env.step(actions)
            final = res.info["final_obs"] if self.cfg.bootstrap_truncation else None
            memory = None
            if self.recurrent:
                memory = self.memory_in if device is not None else self.memory_in.cpu().numpy()
            buf.add(obs, actions, logp, res.rewards, res.terminated, res.truncated, final, memory)
            ep = res.info["episode"]
            if ep is not None:
                ep = {k: to_host(v) for k, v in ep.items()}  # an episode's record, once per episode end
                for e in np.flatnonzero(ep["done"]):
                    episodes.append({k: float(v[e]) for k, v in ep.items() if k != "done"})
            obs = res.obs
        buf.last_obs = obs
        return buf, obs, episodes

    # ------------------------------------------------------------------ advantages
    def advantages(
        self, buf: RolloutBuffer, grid: np.ndarray | None = None
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(advantages, returns, values), each [T, E, N]; advantages z-scored if configured.
        ``grid``: the buffer's grids [T * E, ...] already prepared for the critic (else taken from ``buf``)."""
        t, e, n = buf.rewards.shape
        xp = namespace(buf.rewards)
        flat = lambda x: None if x is None else xp.reshape(x, (t * e, *x.shape[2:]))  # noqa: E731
        grid = flat(buf.grid) if grid is None else grid
        values = xp.reshape(self.values(flat(buf.own), flat(buf.positions), grid), (t, e, n))
        last = buf.last_obs
        last_value = self.values(last.policy_input(), last.positions, last.grid if self.uses_grid else None)
        bootstrap = xp.zeros_like(buf.rewards)
        if self.cfg.bootstrap_truncation and buf.final_obs:
            fo = buf.final_obs
            grid = xp.concat([o.grid for o in fo]) if self.uses_grid else None
            own = xp.concat([o.policy_input() for o in fo])
            v = self.values(own, xp.concat([o.positions for o in fo]), grid)
            for k, (ti, ei) in enumerate(buf.final_index):
                bootstrap[ti, ei] = v[k]
        dones = xp.broadcast_to(buf.dones[:, :, None], (t, e, n))
        if self.cfg.advantage == "gae":
            adv, returns = gae(buf.rewards, values, dones, bootstrap, last_value, self.cfg.gamma, self.cfg.gae_lambda)
        else:  # thesis: rewards-to-go, advantage = R - V
            returns = rewards_to_go(buf.rewards, dones, bootstrap, last_value, self.cfg.gamma)
            adv = returns - values
        if self.cfg.normalize_advantage:
            adv = (adv - xp.mean(adv)) / (xp.std(adv) + 1e-8)
        return xp.astype(adv, xp.float32), returns, values

    # ------------------------------------------------------------------ update
    def set_progress(self, fraction_done: float) -> None:
        """Linear learning-rate annealing (algo.lr_anneal) and exploration-variance annealing
        (algo.action_var_final); a no-op without either."""
        cfg = self.cfg
        if cfg.action_var_final is not None:
            var = cfg.action_var + (cfg.action_var_final - cfg.action_var) * min(1.0, max(0.0, fraction_done))
            with torch.no_grad():
                self.actor.log_std.fill_(0.5 * math.log(var))
        if not cfg.lr_anneal:
            return
        frac = max(0.0, 1.0 - fraction_done)
        for opt, lr in ((self.actor_opt, self.cfg.actor_lr), (self.critic_opt, self.cfg.critic_lr)):
            for group in opt.param_groups:
                group["lr"] = lr * frac

    def update(self, buf: RolloutBuffer) -> dict[str, float]:
        """Estimate advantages, then ``epochs`` x ``minibatches`` PPO-clip steps on actor and critic."""
        cfg = self.cfg
        t, e, n = buf.rewards.shape
        steps = t * e  # minibatches split env steps, so each grid is encoded once with all its rovers
        prepared = self._prepared(buf.grid.reshape(steps, *buf.grid.shape[2:])) if self.uses_grid else None
        adv, returns, values = self.advantages(buf, prepared)
        self.value_norm.update(torch.as_tensor(returns))

        def flat(x: np.ndarray | None) -> torch.Tensor | None:
            return None if x is None else self._t(x.reshape(steps, *x.shape[2:]))

        own, positions = flat(buf.own), flat(buf.positions)
        grid = None if prepared is None else self._t(prepared)
        actions, old_logp = flat(buf.actions), flat(buf.logp)
        memory, starts = flat(buf.memory), flat(buf.starts)
        adv_t = flat(adv)
        target = self.value_norm.normalize(flat(returns))

        stats: dict[str, list[float]] = {k: [] for k in ("actor_loss", "critic_loss", "approx_kl", "clip_frac")}
        for _epoch in range(cfg.epochs):
            for chunks in self._minibatches(t, e, n):
                count = sum(len(idx) for idx, _ in chunks) * n

                # actor: maximise min(ratio * A, clip(ratio, 1 - eps, 1 + eps) * A); critic: MSE to the
                # (normalised) returns. The two share no parameters, so one backward pass of their sum gives
                # each exactly its own gradient, at half the autograd calls.
                self.actor_opt.zero_grad(set_to_none=True)
                self.critic_opt.zero_grad(set_to_none=True)
                actor_loss = critic_loss = kl = clipped = 0.0
                for idx, length in chunks:
                    own_mb = own[idx]  # gathered once for the actor and the critic
                    if length is None:
                        dist = self.actor.dist(own_mb)
                        logp = dist.log_prob(actions[idx]).sum(-1)
                    else:  # idx runs time-major over sequences of ``length`` steps: [length, B] flattened
                        dist, logp = self._unroll(own_mb, actions[idx], memory, starts[idx], idx, length)
                    log_ratio = logp - old_logp[idx]
                    surrogate, ratio = clipped_surrogate(log_ratio, adv_t[idx], cfg.clip)
                    if cfg.entropy_coef > 0:
                        surrogate = surrogate + cfg.entropy_coef * dist.entropy().sum(-1).reshape(len(idx), n)
                    a_loss = -surrogate.sum() / count
                    v = self.critic(own_mb, positions[idx], None if grid is None else grid[idx])
                    c_loss = ((v - target[idx]) ** 2).sum() / count
                    (a_loss + c_loss).backward()
                    actor_loss += a_loss.item()
                    critic_loss += c_loss.item()
                    with torch.no_grad():
                        kl += ((ratio - 1) - log_ratio).sum().item() / count
                        clipped += ((ratio - 1).abs() > cfg.clip).float().sum().item() / count
                self._step(self.actor, self.actor_opt, actor_loss, "actor")
                self._step(self.critic, self.critic_opt, critic_loss, "critic")

                stats["actor_loss"].append(actor_loss)
                stats["critic_loss"].append(critic_loss)
                stats["approx_kl"].append(kl)
                stats["clip_frac"].append(clipped)

        xp = namespace(returns)
        var_r = float(xp.var(returns))
        explained = float("nan") if var_r == 0 else 1.0 - float(xp.var(returns - values)) / var_r
        out = {k: float(np.mean(v)) for k, v in stats.items()}
        out.update(
            explained_variance=explained,
            value_mean=float(xp.mean(values)),
            return_mean=float(xp.mean(returns)),
            action_std=float(self.actor.log_std.detach().exp().mean()),
            actor_lr=self.actor_opt.param_groups[0]["lr"],
        )
        return out

    def _unroll(self, own: torch.Tensor, actions: torch.Tensor, memory: torch.Tensor, starts: torch.Tensor,
                idx: torch.Tensor, length: int) -> tuple[torch.distributions.Normal, torch.Tensor]:
        """The recurrent actor over sequences (rows of ``idx`` time-major, [length * B]): its distribution
        [length, B, N, 2] and the actions' log-probabilities in ``idx``'s order [length * B, N]."""
        seq = lambda x: x.reshape(length, -1, *x.shape[1:])  # noqa: E731
        dist = self.actor.unroll(seq(own), memory[idx[: len(idx) // length]], seq(starts))
        return dist, dist.log_prob(seq(actions)).sum(-1).reshape(len(idx), -1)

    def _minibatches(self, t: int, e: int, n: int) -> list[list[tuple[torch.Tensor, int | None]]]:
        """One epoch's minibatches, each a list of (flat step indices, sequence length) chunks whose gradients
        add up: env steps for a feed-forward actor (length None); for a recurrent one, whole sequences of up to
        ``bptt_steps`` consecutive steps of one environment, indexed time-major, chunks holding one length."""
        cfg = self.cfg
        if not self.recurrent:
            chunk = max(1, cfg.chunk_size // n)
            order = self.np_rng.permutation(t * e) if cfg.minibatches > 1 else np.arange(t * e)
            return [[(c, None) for c in torch.as_tensor(mb, device=self.device).split(chunk)]
                    for mb in np.array_split(order, cfg.minibatches)]
        starts = np.arange(0, t, cfg.bptt_steps)
        units = [(int(t0), env) for t0 in starts for env in range(e)]  # (first step, environment)
        order = self.np_rng.permutation(len(units)) if cfg.minibatches > 1 else np.arange(len(units))
        plan = []
        for mb in np.array_split(order, cfg.minibatches):
            chunks = []
            by_length: dict[int, list[tuple[int, int]]] = {}
            for u in mb:
                t0, env = units[u]
                by_length.setdefault(min(cfg.bptt_steps, t - t0), []).append((t0, env))
            for length, seqs in by_length.items():
                per_chunk = max(1, cfg.chunk_size // (n * length))
                for k in range(0, len(seqs), per_chunk):
                    part = np.array(seqs[k : k + per_chunk])  # [B, 2]
                    idx = (part[None, :, 0] + np.arange(length)[:, None]) * e + part[None, :, 1]  # [length, B]
                    chunks.append((torch.as_tensor(idx.reshape(-1), device=self.device), length))
            plan.append(chunks)
        return plan

    def _step(self, net: nn.Module, opt: torch.optim.Optimizer, loss: float, name: str) -> None:
        grad_norm = nn.utils.clip_grad_norm_(net.parameters(), self.cfg.max_grad_norm)
        if not (math.isfinite(loss) and torch.isfinite(grad_norm)):
            raise NonFiniteLossError(f"{name} loss is {loss}, gradient norm {float(grad_norm)}; update not applied")
        opt.step()
        # a sum is finite only if every element is: one check for the network, not one per tensor
        if not torch.isfinite(torch.stack([p.sum() for p in net.parameters()])).all():
            raise NonFiniteLossError(f"{name} parameters became non-finite after an Adam step")

    # ------------------------------------------------------------------ state
    def init_from(self, data: dict[str, Any]) -> None:
        """Fine-tuning: actor, critic and value normaliser of a checkpoint, or the actor of a policy file; the
        optimisers stay fresh."""
        if data["format"] == POLICY_FORMAT:
            self.actor.load_state_dict(data["actor"])
        else:
            self.actor.load_state_dict(data["learner"]["actor"])
            self.critic.load_state_dict(data["learner"]["critic"])
            self.value_norm.load_state_dict(data["learner"]["value_norm"])

    def state_dict(self) -> dict:
        return {
            "actor": self.actor.state_dict(),
            "critic": self.critic.state_dict(),
            "actor_opt": self.actor_opt.state_dict(),
            "critic_opt": self.critic_opt.state_dict(),
            "value_norm": self.value_norm.state_dict(),
            "torch_gen": self.gen.get_state(),
            "torch_rng": torch.get_rng_state(),
            "np_rng": self.np_rng.bit_generator.state,
            **({"actor_memory": None if self.memory is None else self.memory.clone()} if self.recurrent else {}),
        }

    def load_state_dict(self, state: dict) -> None:
        self.actor.load_state_dict(state["actor"])
        self.critic.load_state_dict(state["critic"])
        self.actor_opt.load_state_dict(state["actor_opt"])
        self.critic_opt.load_state_dict(state["critic_opt"])
        for opt, lr in ((self.actor_opt, self.cfg.actor_lr), (self.critic_opt, self.cfg.critic_lr)):
            for group in opt.param_groups:  # the config's rates, not the saved ones (set_progress anneals them)
                group["lr"] = lr
        self.value_norm.load_state_dict(state["value_norm"])
        self.gen.set_state(state["torch_gen"])
        torch.set_rng_state(state["torch_rng"])
        self.np_rng.bit_generator.state = state["np_rng"]
        if self.recurrent:
            self.memory = state["actor_memory"]
