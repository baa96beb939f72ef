"""The environment section of a config: counts, radii, sensing, rewards, backend, scenario."""

from __future__ import annotations

import re
from dataclasses import dataclass, field
from typing import Literal

from mjswarm.envs.faults import FaultConfig
from mjswarm.envs.features import FeatureConfig
from mjswarm.envs.mujoco_config import MujocoConfig
from mjswarm.layout import LayoutConfig
from mjswarm.scenarios.registry import SCENARIOS, ScenarioSections
from mjswarm.typedconfig import require

ScenarioName = Literal[tuple(SCENARIOS)]  # type: ignore[valid-type]
"""The registered scenario names (a bad one fails listing them)."""

SIZE_LIMITS = {"num_envs": 65_536, "num_agents": 1000, "max_steps": 1_000_000, "lidar_beams": 3600}
"""Upper bounds of the size fields: beyond them the arrays exhaust memory long before anything useful runs (the
warp backend batches thousands of worlds on a GPU: 8,192 in ``scripts/gpu_check.sh``)."""

MAX_GRID_CELLS = 2000
"""Most occupancy cells per axis (an [E, 3, H, W] uint8 grid per step)."""


@dataclass
class EnvConfig:
    """Swarm exploration environment (defaults: thesis Table 1)."""

    backend: Literal["kinematic", "mujoco", "warp"] = "kinematic"
    """kinematic: the thesis model, vectorised; mujoco: MJCF physics with a low-level controller; warp: the same
    MJCF physics, every environment a world of one batched MuJoCo Warp model (slide rover, flat ground)."""
    scenario: ScenarioName = "exploration"
    """The task (mjswarm/scenarios): exploration (the thesis's: collect targets) or coverage (sweep the free
    ground with the rovers' sensor footprints); its settings are env.scenarios.<name>."""
    num_envs: int = 8
    """Environments stepped together (the batch dimension E)."""
    num_agents: int = 7
    """Rovers per environment (N)."""
    rover_radius: float = 1.05
    """Rover disc radius (collision radius / 2 in the thesis)."""
    collision_radius: float = 2.1
    """Two rovers whose centres are this close or closer are in collision: at least the rover diameter
    (2 * rover_radius, the thesis's value: discs that touch collide); more is a safety margin."""
    target_radius: float = 1.0
    """A target is collected when a rover ends a step closer than this to it."""
    max_action: float = 2.0
    """Guidance actions (dx, dy) are clipped to [-max_action, max_action] per axis."""
    max_steps: int = 100
    """Episode length; reaching it truncates the episode."""
    lidar_beams: int = 36
    """Beams evenly spaced over 360 degrees, the first along +x, counter-clockwise."""
    lidar_range: float = 20.0
    """Beam length; readings are divided by it (1.0 = nothing in range)."""
    lidar_occlusion: bool = False
    """If true a beam stops at its first hit of any class: farther channels read 1.0."""
    action_latency: int = 0
    """Guidance actions reach the rovers this many steps late (0: none); a fidelity knob."""
    lidar_noise: float = 0.0
    """Std of Gaussian noise added to normalised LIDAR readings (clipped to [0, 1])."""
    device: str = "host"
    """Where the environment's state and task rules live: host keeps them in NumPy arrays (every backend); a torch
    device (cpu, cuda, cuda:N) keeps them in torch tensors there beside the physics, so a step's rules,
    observations and rewards never leave it (env.backend=warp with either task, without faults, LIDAR
    noise, action latency or worker processes)."""
    workers: int = 1
    """Processes that step the environments, each a contiguous shard of them (1: this process). Results are
    bit-identical for any count; on a 2-core machine 2 pays where env steps are costly (MuJoCo)."""
    ray: str | None = None
    """Run the ``workers`` shards as Ray actors on this cluster ('auto', 'ray://host:10001', 'host:6379', or
    'local' for a private instance) instead of local processes; None: local processes. Bit-identical too."""
    occupancy_grid: bool = True
    """Compute the critic's shared occupancy grid (MAPPO needs it; IPPO does not)."""
    grid_cells: tuple[int, int] = (100, 100)
    """Occupancy grid size (W, H) in cells."""
    occupancy: Literal["auto", "raster", "rendered"] = "auto"
    """raster: analytic; rendered: MuJoCo off-screen segmentation (mujoco only); auto: rendered on mujoco."""
    reward_type: Literal["local", "mixed", "global"] = "local"
    """Thesis Eq. 7: own targets, own + mixed_weight * team, or team targets."""
    collision_weight: float = 1.0 / 7.0
    """Penalty per step in collision (always individual)."""
    mixed_weight: float = 0.2
    """Weight of the team's targets in the mixed reward."""
    features: FeatureConfig = field(default_factory=FeatureConfig)
    """Policy inputs beyond the LIDAR (own position, last action, time, the swarm's coverage memory)."""
    faults: FaultConfig = field(default_factory=FaultConfig)
    """Robot and perception faults the thesis assumes away: rover failures, pose-estimate noise, LIDAR beam
    dropout (all off)."""
    layout: LayoutConfig = field(default_factory=LayoutConfig)
    """How layouts are generated."""
    mujoco: MujocoConfig = field(default_factory=MujocoConfig)
    """Physics settings (mujoco backend only)."""
    scenarios: ScenarioSections = field(default_factory=ScenarioSections)
    """Each scenario's settings; only env.scenario's section is read."""

    def validate(self) -> None:
        for name, hi in SIZE_LIMITS.items():
            value = getattr(self, name)
            require(value >= 1, f"env.{name}", f"must be >= 1, got {value}")
            require(value <= hi, f"env.{name}", f"must be <= {hi} (memory), got {value}")
        for name in ("rover_radius", "collision_radius", "target_radius", "max_action", "lidar_range"):
            value = getattr(self, name)
            require(value > 0, f"env.{name}", f"must be > 0, got {value}")
        w, h = self.layout.map_size
        require(
            self.max_action <= max(w, h),
            "env.max_action",
            f"must be at most the map's larger side ({max(w, h)} m), got {self.max_action}",
        )
        require(
            1 <= self.workers <= self.num_envs,
            "env.workers",
            f"must lie in [1, env.num_envs={self.num_envs}], got {self.workers}",
        )
        require(self.ray is None or self.ray.strip() != "", "env.ray",
                "must be a Ray address ('auto', 'ray://host:10001', 'host:6379', 'local') or null")
        require(self.action_latency >= 0, "env.action_latency", f"must be >= 0, got {self.action_latency}")
        require(
            0 <= self.lidar_noise <= 1, "env.lidar_noise", f"must lie in [0, 1], got {self.lidar_noise}"
        )
        require(self.collision_weight >= 0, "env.collision_weight", f"must be >= 0, got {self.collision_weight}")
        require(self.mixed_weight >= 0, "env.mixed_weight", f"must be >= 0, got {self.mixed_weight}")
        require(
            1 <= min(self.grid_cells) and max(self.grid_cells) <= MAX_GRID_CELLS,
            "env.grid_cells",
            f"must lie in [1, {MAX_GRID_CELLS}] per axis, got {list(self.grid_cells)}",
        )
        require(
            self.occupancy != "rendered" or self.backend == "mujoco",
            "env.occupancy",
            "'rendered' needs env.backend=mujoco; allowed with kinematic: ['raster']",
        )
        require(
            2 * self.rover_radius < min(w, h),
            "env.rover_radius",
            f"a rover of radius {self.rover_radius} does not fit a {w} x {h} map",
        )
        require(
            self.collision_radius >= 2 * self.rover_radius,
            "env.collision_radius",
            f"must be >= 2 * env.rover_radius = {2 * self.rover_radius:g} (the rover diameter: rovers that touch "
            f"are in collision; more is a safety margin), got {self.collision_radius:g}",
        )
        self.layout.check_ring(self.num_agents, self.collision_radius)
        require(
            self.faults.pose_noise == 0 or self.features.position or self.features.coverage,
            "env.faults.pose_noise",
            "perturbs the policy's own-position inputs; it needs env.features.position or env.features.coverage "
            f"(both off), got {self.faults.pose_noise}",
        )
        if self.device != "host":
            require(re.fullmatch(r"cpu|cuda(:\d+)?", self.device) is not None, "env.device",
                    f"must be 'host' or a torch device: 'cpu', 'cuda', 'cuda:N'; got {self.device!r}")
            for ok, name, what in (
                (self.backend == "warp", "env.backend", f"a device-resident state needs env.backend=warp, got "
                                                        f"{self.backend!r} (allowed: ['warp'])"),
                (not self.faults.any, "env.faults", "faults run on the host state only (env.device=host)"),
                (self.lidar_noise == 0, "env.lidar_noise", "LIDAR noise runs on the host state only"),
                (self.action_latency == 0, "env.action_latency", "action latency runs on the host state only"),
                (self.workers == 1 and self.ray is None, "env.workers", "a device-resident state is one process"),
            ):
                require(ok, name, what)
        if self.backend != "kinematic" and self.mujoco.world == "terrain":
            self.mujoco.terrain.check_map(self.layout.map_size)
        SCENARIOS[self.scenario].check_env(self)

    @property
    def occupancy_mode(self) -> str:
        """The occupancy source in effect: 'raster' or 'rendered'."""
        if self.occupancy == "auto":
            return "rendered" if self.backend == "mujoco" else "raster"
        return self.occupancy

    @property
    def obs_dim(self) -> int:
        """LIDAR values per rover."""
        return 3 * self.lidar_beams

    @property
    def policy_dim(self) -> int:
        """Values per rover that the shared actor sees: the LIDAR, then ``features``."""
        return self.obs_dim + self.features.dim
