"""A privileged planner: it knows every target and rock, and plans each rover's visits.

PRIVILEGED: it reads the environment's state (layouts, rover positions, which targets are left)
instead of the observation, so it is an upper reference of what ``max_steps`` guidance steps allow
under the motion rules, not a policy a learner could match from LIDAR alone. It must be bound to
the environment it acts in (``bind(env)``; ``evaluate``, ``record_episodes`` and the tools do that).

Every step it replans from the current state (receding horizon, so it also drives the MuJoCo
backend, whose moves land near, not on, their setpoints):

- distances are guidance steps under the motion rule (``geodesic.step_grid``: moves of up to
  ``max_action`` per axis whose end must be legal, so rocks are driven around);
- tours: greedy minimum-completion-time insertion - repeatedly give the (rover, target) pair
  that would be visited soonest to that rover, each rover continuing from its last target - until
  every rover knows its next target;
- the move: the legal end point within reach that is fewest steps from that target (its goal point
  when within reach: the target, or the nearest legal point for a target by the map edge).

Rover-rover collisions are not avoided (they cost reward, not targets).
"""

from __future__ import annotations

import numpy as np

from mjswarm.envs.config import EnvConfig
from mjswarm.envs.core import Observation
from mjswarm.layout import Layout, rect_disc_overlap
from mjswarm.policies.geodesic import CELLS_PER_STEP, StepGrid, step_grid


class _Plan:
    """What the planner keeps per layout: the step grid and the target-to-target step matrix."""

    def __init__(self, layout: Layout, cfg: EnvConfig) -> None:
        self.layout = layout
        self.grid = step_grid(layout, cfg.rover_radius, cfg.target_radius, cfg.max_action)
        grid: StepGrid = self.grid
        t = len(layout.targets)
        if t:
            d2 = ((grid.centres[None] - layout.targets[:, None, None, :]) ** 2).sum(-1)
            goal = np.where(grid.fields == 0, d2, np.inf).reshape(t, -1).argmin(axis=1)  # nearest goal cell
            self.between = grid.fields.reshape(t, -1)[:, goal].T / CELLS_PER_STEP  # [from, to] steps
        else:
            self.between = np.zeros((0, 0))


class PlannerPolicy:
    """Greedy tours over every remaining target, replanned each step (privileged: needs ``bind(env)``)."""

    privileged = True

    def __init__(self, env_cfg: EnvConfig) -> None:
        self.cfg = env_cfg
        self.env = None
        self._plans: list[_Plan | None] = []

    def bind(self, env) -> None:
        """Act in ``env`` (a ``SwarmEnv``): read its layouts, positions and remaining targets."""
        self.env = env
        self._plans = [None] * env.num_envs

    def act(self, obs: Observation, deterministic: bool = True) -> np.ndarray:
        """Actions [E, N, 2] towards each rover's next planned target (``obs`` is not used)."""
        env = self.env
        if env is None:
            raise RuntimeError("the planner is privileged: call bind(env) with the environment it acts in")
        actions = np.zeros((env.num_envs, env.num_agents, 2), dtype=np.float32)
        for i, layout in enumerate(env.layouts):
            if layout is None:
                continue
            plan = self._plans[i]
            if plan is None or plan.layout is not layout:
                plan = self._plans[i] = _Plan(layout, env.cfg)
            alive = env.targets_alive[i, : len(layout.targets)]
            actions[i] = self._moves(plan, env.positions[i], alive)
        return actions

    def _moves(self, plan: _Plan, pos: np.ndarray, alive: np.ndarray) -> np.ndarray:
        """[N, 2] moves of one environment's rovers."""
        grid, m, n = plan.grid, self.cfg.max_action, len(pos)
        out = np.zeros((n, 2))
        if not alive.any():
            return out
        # Legal end points within reach of each rover: free cell centres within max_action per axis.
        row, col = grid.index(pos)
        reach = int(np.ceil(m / grid.cell)) + 1
        offsets = np.arange(-reach, reach + 1)
        h, w = grid.free.shape
        rr = np.clip(row[:, None, None] + offsets[None, :, None], 0, h - 1)
        cc = np.clip(col[:, None, None] + offsets[None, None, :], 0, w - 1)
        rr, cc = np.broadcast_arrays(rr, cc)
        ends = grid.centres[rr, cc]  # [N, K, K, 2]
        ok = grid.free[rr, cc] & (np.abs(ends - pos[:, None, None]).max(-1) <= m + 1e-9)
        flat_ok, flat_ends = ok.reshape(n, -1), ends.reshape(n, -1, 2)
        dist = grid.fields[:, rr, cc].reshape(len(alive), n, -1)  # [T, N, K*K] cells to each target
        dist = np.where(flat_ok[None], dist, np.inf)
        best = dist.argmin(axis=2)  # [T, N]
        steps = 1.0 + np.take_along_axis(dist, best[..., None], 2)[..., 0].T / CELLS_PER_STEP  # [N, T]
        steps[:, ~alive] = np.inf
        first = self._first_targets(steps, plan.between)
        for r in np.flatnonzero(first >= 0):
            t = first[r]
            goal = grid.goals[t]
            direct = np.abs(goal - pos[r]).max() <= m and self._legal(plan.layout, goal)
            out[r] = goal - pos[r] if direct else flat_ends[r, best[t, r]] - pos[r]
        return out

    @staticmethod
    def _first_targets(steps: np.ndarray, between: np.ndarray) -> np.ndarray:
        """[N] each rover's next target (-1: none) from greedy minimum-completion-time tours.

        steps [N, T]: guidance steps from each rover to each target (inf: gone or unreachable);
        between [T, T]: steps from target to target.
        """
        n, _ = steps.shape
        open_ = np.isfinite(steps).any(axis=0)
        first = np.full(n, -1)
        last = np.full(n, -1)
        clock = np.zeros(n)
        while open_.any() and (first < 0).any():
            legs = np.where((last >= 0)[:, None], between[np.maximum(last, 0)], steps)
            finish = np.where(open_[None], clock[:, None] + legs, np.inf)
            r, t = np.unravel_index(np.argmin(finish), finish.shape)
            if not np.isfinite(finish[r, t]):
                break
            clock[r] = finish[r, t]
            last[r] = t
            if first[r] < 0:
                first[r] = t
            open_[t] = False
        return first

    def _legal(self, layout: Layout, point: np.ndarray) -> bool:
        """A rover may end a move centred at ``point`` (inside the map, off every rock)."""
        r = self.cfg.rover_radius
        w, h = layout.map_size
        if not (r <= point[0] <= w - r and r <= point[1] <= h - r):
            return False
        return not (len(layout.obstacles) and rect_disc_overlap(layout.obstacles, point[None], r).any())
