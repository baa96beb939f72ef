"""The ``env.mujoco`` section: physics, rover model and low-level controller settings."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

from mjswarm.typedconfig import require


@dataclass
class MujocoConfig:
    """Settings of the MuJoCo backend (ignored by the kinematic one)."""

    rover: Literal["slide", "diffdrive"] = "slide"
    """slide: x/y slide joints with position actuators; diffdrive: two driven wheels and a caster."""
    timestep: float = 0.005
    """Physics timestep in seconds."""
    guidance_period: float = 0.5
    """Seconds the low-level controller runs per guidance action."""

    def validate(self) -> None:
        require(self.timestep > 0, "env.mujoco.timestep", f"must be > 0, got {self.timestep}")
        require(
            self.guidance_period >= self.timestep,
            "env.mujoco.guidance_period",
            f"must be >= timestep ({self.timestep}), got {self.guidance_period}",
        )
