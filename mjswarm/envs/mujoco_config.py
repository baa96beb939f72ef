"""The ``env.mujoco`` section: physics, rover model, low-level controller, sensing and workers."""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Literal, get_args

from mjswarm.envs.rovers import ROVERS
from mjswarm.envs.terrain_config import TerrainConfig
from mjswarm.typedconfig import require

World = Literal["flat", "terrain"]
"""The ground rovers drive on (``env.mujoco.world``)."""

SANE_RANGES = {
    "rover_mass": (0.1, 1.0e4), "kp": (0.0, 1.0e7), "kv": (0.0, 1.0e6), "force_limit": (0.0, 1.0e6),
    "wheel_gain": (0.0, 1.0e4), "wheel_torque_limit": (0.0, 1.0e4), "drive_gain": (0.0, 100.0),
    "heading_gain": (0.0, 100.0), "max_speed": (0.0, 100.0), "max_turn_rate": (0.0, 100.0), "wheel_accel": (0.0, 100.0),
    "goal_tolerance": (0.0, 10.0), "ground_friction": (0.0, 10.0), "rock_height": (0.0, 100.0),
    "wall_thickness": (0.0, 100.0), "marker_height": (0.0, 100.0), "beam_height": (0.0, 100.0),
    "runaway_speed": (0.0, 1.0e3), "guidance_period": (0.0, 60.0), "control_period": (0.0, 60.0),
}
"""Physically sane ranges (SI units) of the numeric fields: outside them MuJoCo blows up or the task stops
making sense (a 1 g rover, a 10 GN servo). Zero is allowed only for NON_NEGATIVE fields."""

NON_NEGATIVE = ("kv", "drive_gain", "heading_gain", "goal_tolerance")

ROVER_TIMESTEPS = {name: model.timestep for name, model in ROVERS.items()}
"""Default physics timestep of each rover model (s), from the rover registry (``mjswarm/envs/rovers.py``):
slide 0.01, diffdrive 0.01, the coarsest that end a guidance step within ~5 cm of a 0.0005 s simulation."""


@dataclass
class MujocoConfig:
    """Settings of the MuJoCo backend (ignored by the kinematic one)."""

    rover: str = "slide"
    """A rover of the registry (mjswarm/envs/rovers.py). slide: x/y slide joints with position actuators;
    diffdrive: two driven wheels and two casters."""
    rover_file: str | None = None
    """MJCF file of the rover (a body named 'rover'), tuned and driven as ``rover``; None: the registry's asset."""
    timestep: float | None = None
    """Physics timestep (s); None: the rover model's default (the registry: slide 0.01, diffdrive 0.01)."""
    guidance_period: float = 0.5
    """Seconds the low-level controller runs per guidance action."""
    integrator: Literal["Euler", "implicitfast", "implicit", "RK4"] = "implicitfast"
    """MuJoCo integrator; implicitfast keeps stiff actuator damping stable at large timesteps."""
    rover_mass: float = 20.0
    """Mass of the rover shell in kg (wheels and casters come on top for diffdrive)."""
    kp: float = 2880.0
    """slide: position gain of each axis actuator (N/m); with kv, critically damped at ~12 rad/s."""
    kv: float = 480.0
    """slide: velocity gain of each axis actuator (N s/m)."""
    force_limit: float = 1500.0
    """slide: actuator force limit per axis (N)."""
    wheel_gain: float = 40.0
    """diffdrive: velocity-servo gain of each wheel (N m s/rad)."""
    wheel_torque_limit: float = 40.0
    """diffdrive: wheel torque limit (N m); about what the grip of a wheel on the default ground
    (friction 1) transmits, so a wheel slips when the servo saturates."""
    control_period: float = 0.1
    """diffdrive: seconds between go-to-goal controller updates (10 Hz; a multiple of timestep). Between
    updates MuJoCo ramps the wheel speeds itself, so a longer period costs no step in the command;
    it costs Python calls (each update ends one physics rollout)."""
    drive_gain: float = 3.0
    """diffdrive: forward speed per metre of distance to the setpoint (1/s)."""
    heading_gain: float = 3.0
    """diffdrive: turn rate per radian of heading error (1/s)."""
    max_speed: float = 5.0
    """diffdrive: forward speed limit (m/s)."""
    max_turn_rate: float = 2.0
    """diffdrive: turn rate limit (rad/s)."""
    wheel_accel: float = 4.0
    """diffdrive, ramped wheel servos (the packaged asset): the largest acceleration of a wheel's rim speed
    the controller commands (m/s^2). MuJoCo ramps each wheel's speed setpoint at up to this rate, and
    speed and turn rate never exceed what half of it brakes to a stop at the goal. 4 m/s^2 needs ~30 N m
    of the 40 a wheel has (motor inertia included) and stays inside the grip of the default ground
    (friction 1); on slippery ground (friction below ~0.5) the wheels spin."""
    goal_tolerance: float = 0.05
    """diffdrive: the rover stops within this distance of its setpoint (m)."""
    ground_friction: float = 1.0
    """Sliding friction of the ground; it governs every wheel contact (the ground has contact priority)."""
    rock_height: float = 1.5
    """Height of rock boxes and walls (m)."""
    wall_thickness: float = 1.0
    """Thickness of the four boundary walls (their inner faces are the map edges)."""
    marker_height: float = 0.8
    """Height of the target marker cylinders (m); rovers drive through them."""
    beam_height: float = 0.4
    """Height of the LIDAR beams; must cross rover shells, rocks and markers."""
    render_scale: int = 4
    """rendered occupancy: pixels per grid cell along each axis (max-pooled into cells)."""
    runaway_speed: float = 50.0
    """A rover faster than this (m/s) counts as diverged physics; its environment is reset."""
    max_reset_fraction: float = 0.2
    """Training stops with an error when more of the last 20 finished episodes than this fraction ended in a
    physics reset (before 20 have finished: when 3 or more have and every one did; 1.0: never stop)."""
    workers: int = 1
    """Threads that run the batch's native loops together (physics chunks, LIDAR casts; ``mjswarm.native_team``);
    the step's Python stays on the calling thread."""
    graph_capture: bool = True
    """warp backend: record each chunk of physics steps (with its contact flags) once as a Warp graph and replay
    it, a CUDA graph on a GPU, Warp's C++ replay on a CPU (``warp_graphs``): bit-identical to launching its kernels
    one by one (false), with one call instead of ~115 launches per physics step. Ignored by the other backends."""
    world: World = "flat"
    """flat: a ground plane at z = 0. terrain: a seeded heightfield per layout (hills, craters, roughness;
    ``terrain``) that rocks, markers and rovers stand on; diffdrive rovers tilt and slip on its slopes, slide
    rovers follow it on an added vertical slide joint."""
    terrain: TerrainConfig = field(default_factory=TerrainConfig)
    """The heightfield of world=terrain (ignored on flat)."""

    def validate(self) -> None:
        require(self.rover in ROVERS, "env.mujoco.rover", f"{self.rover!r} is not one of {sorted(ROVERS)}")
        worlds = list(get_args(World))
        require(self.world in worlds, "env.mujoco.world", f"{self.world!r} is not one of {worlds}")
        model = ROVERS[self.rover]
        if self.timestep is not None:
            require(
                math.isfinite(self.timestep) and 0 < self.timestep <= 0.1,
                "env.mujoco.timestep",
                f"must lie in (0, 0.1] s (null: the rover default), got {self.timestep}",
            )
        dt = self.physics_timestep
        require(
            self.guidance_period >= dt,
            "env.mujoco.guidance_period",
            f"must be >= the physics timestep ({dt}), got {self.guidance_period}",
        )
        require(
            model.controller != "go_to_goal" or self.control_period >= dt,
            "env.mujoco.control_period",
            f"must be >= the physics timestep ({dt}), got {self.control_period} (the diffdrive controller's period)",
        )
        # A period that is no multiple of the step would run rounded (0.096 s for 0.1 s at 0.008 s steps),
        # off the update times of a finer simulation: measured, 0.008 s steps then end 0.058 m from the
        # 0.0005 s reference, further than 0.01 s steps (0.046 m).
        ratio = self.control_period / dt
        require(
            model.controller != "go_to_goal" or abs(ratio - round(ratio)) < 1e-6 * max(1.0, ratio),
            "env.mujoco.control_period",
            f"must be a multiple of the physics timestep ({dt}), got {self.control_period}",
        )
        for name, (lo, hi) in SANE_RANGES.items():
            value = getattr(self, name)
            require(
                math.isfinite(value) and lo <= value <= hi and (value > 0 or name in NON_NEGATIVE),
                f"env.mujoco.{name}",
                f"must lie in {'[' if name in NON_NEGATIVE else '('}{lo:g}, {hi:g}], got {value}",
            )
        if model.tuning == "position_servo":
            omega = math.sqrt(self.kp / self.rover_mass)
            require(
                omega * dt <= 1.0,
                "env.mujoco.kp",
                f"the slide servo's frequency sqrt(kp / rover_mass) = {omega:.3g} rad/s is too fast for the "
                f"timestep {dt} s (needs <= 1 / timestep = {1 / dt:.3g}); lower kp or raise rover_mass",
            )
        require(
            self.beam_height < min(self.rock_height, self.marker_height),
            "env.mujoco.beam_height",
            f"beams at {self.beam_height} m must pass below the tops of rocks ({self.rock_height}) "
            f"and markers ({self.marker_height})",
        )
        require(
            1 <= self.render_scale <= 16, "env.mujoco.render_scale", f"must lie in [1, 16], got {self.render_scale}"
        )
        require(self.workers >= 1, "env.mujoco.workers", f"must be >= 1, got {self.workers}")
        require(
            0.0 <= self.max_reset_fraction <= 1.0,
            "env.mujoco.max_reset_fraction",
            f"must lie in [0, 1], got {self.max_reset_fraction}",
        )
        if self.rover_file is not None:
            require(Path(self.rover_file).is_file(), "env.mujoco.rover_file", f"{self.rover_file!r} does not exist")

    @property
    def physics_timestep(self) -> float:
        """The timestep the scene is compiled with: ``timestep``, or the rover model's default."""
        return self.timestep if self.timestep is not None else ROVERS[self.rover].timestep

    @property
    def substeps(self) -> int:
        """Physics steps per guidance step."""
        return max(1, round(self.guidance_period / self.physics_timestep))

    @property
    def control_substeps(self) -> int:
        """Physics steps between controller updates."""
        return max(1, round(self.control_period / self.physics_timestep))
