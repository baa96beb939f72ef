"""The rover registry of the MuJoCo backend: a rover name -> its MJCF asset, actuator tuning, controller and
default physics timestep.

A new rover is one MJCF file under ``assets/rovers/`` (a body ``rover`` with a geom ``shell``, two
actuators) plus one entry in ``ROVERS``; ``env.mujoco.rover`` then accepts its name. Tunings and
controllers are named here and implemented in the MuJoCo package (``rover.TUNINGS``,
``controller.CONTROLLERS``), so that validating a config never imports MuJoCo.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

Tuning = Literal["position_servo", "wheel_velocity"]
"""How ``env.mujoco`` tunes the two actuators. position_servo: kp, kv and force_limit per axis;
wheel_velocity: wheel_gain and wheel_torque_limit per wheel."""

ControllerName = Literal["setpoint", "go_to_goal"]
"""What turns a guidance setpoint into actuator commands. setpoint: the servos' command is the setpoint
itself; go_to_goal: a heading + distance P controller writing wheel speeds every control_period."""


@dataclass(frozen=True)
class RoverModel:
    """One rover model: what the MuJoCo backend needs to build, tune and drive it."""

    asset: str
    """MJCF file name under assets/rovers/."""
    timestep: float
    """Default physics timestep (s): the coarsest that ends a guidance step within ~5 cm of a 0.0005 s
    simulation (scripts/timestep_convergence.py)."""
    tuning: Tuning
    """Which env.mujoco gains set the actuators."""
    controller: ControllerName
    """The low-level controller."""
    actuators: tuple[str, str]
    """Names of the two actuators in the asset, in the controller's order (x, y or left, right)."""
    wheels: tuple[str, str] | None = None
    """go_to_goal: the left and right wheel bodies, each with a geom of the same name whose first size is
    the wheel radius (the track and radius come from the model, not from constants)."""
    summary: str = ""
    """One line for the docs and ``--help``."""


ROVERS: dict[str, RoverModel] = {
    # The servo and shell contacts need 100 Hz.
    "slide": RoverModel(
        asset="slide.xml", timestep=0.01, tuning="position_servo", controller="setpoint", actuators=("x", "y"),
        summary="x/y slide joints with position actuators (the default)",
    ),
    # 100 Hz: with the motors' reflected inertia (armature), frictionless casters and wheel speeds ramped
    # inside MuJoCo its guidance steps end within 5 cm of a 0.0005 s simulation (0.046 m over
    # scripts/timestep_convergence.py's three steps; every lever in scripts/bench_diffdrive.py). The
    # rover before issue #13 needed 0.002 s and still drifted 0.27 m.
    "diffdrive": RoverModel(
        asset="diffdrive.xml", timestep=0.01, tuning="wheel_velocity", controller="go_to_goal",
        actuators=("left", "right"), wheels=("wheel_left", "wheel_right"),
        summary="a free chassis on two driven wheels and two casters, go-to-goal control",
    ),
}
"""Every rover ``env.mujoco.rover`` accepts."""


def rover_model(name: str) -> RoverModel:
    """The registry entry of ``name`` (KeyError naming the known rovers otherwise)."""
    try:
        return ROVERS[name]
    except KeyError:
        raise KeyError(f"unknown rover {name!r}; known: {sorted(ROVERS)}") from None
