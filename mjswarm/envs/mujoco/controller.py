"""Low-level controllers: turn guidance setpoints (world x, y per rover) into actuator commands.

``setpoint`` (the slide rover): the position actuators are the controller; the command is the
setpoint itself. ``go_to_goal`` (differential drive): distance and heading P control, driving
backwards when the goal lies behind, updated every ``control_period``; it sets how fast MuJoCo ramps
each wheel's speed setpoint (at most ``wheel_accel``), so no Python runs between updates.
The rover registry (``mjswarm/envs/rovers.py``) names each rover's controller.
"""

from __future__ import annotations

import mujoco
import numpy as np

from mjswarm.arrays import namespace
from mjswarm.envs.mujoco.rover import RoverJoints
from mjswarm.envs.mujoco_config import MujocoConfig


class SlideController:
    """Position servos per axis: ctrl = setpoint in joint coordinates."""

    def __init__(self, model: mujoco.MjModel, rovers: RoverJoints, cfg: MujocoConfig) -> None:
        self.rovers = rovers
        self.actuators = rovers.actuators.ravel()

    def set_goal(self, data: mujoco.MjData, setpoints: np.ndarray) -> None:
        data.ctrl[self.actuators] = self.controls(setpoints, self.rovers.home)

    def controls(self, setpoints: np.ndarray, homes: np.ndarray) -> np.ndarray:
        """The commands [..., 2N] (for ``actuators``) of setpoints [..., N, 2] for rovers of homes [..., N, 3] (each
        world's own ``RoverJoints.home``: a slide joint is relative to it): one call for many worlds."""
        return (setpoints - homes[..., :2]).reshape(*setpoints.shape[:-2], -1)

    def update(self, data: mujoco.MjData) -> None:
        """Nothing to do between guidance steps: the servos hold the setpoint."""

    @property
    def needs_updates(self) -> bool:
        return False


class GoToGoalController:
    """Heading + distance P controller for a differential-drive rover.

    Every control period it turns the pose and the goal into wheel-speed targets. With ramped wheel
    servos (integrator activations, the packaged asset) it writes each wheel's ramp rate, at most
    ``wheel_accel``, that reaches its target by the next update, and MuJoCo moves the speed setpoints
    at every physics step in between; with plain velocity servos (no activation dynamics, e.g. an
    older ``rover_file``) it writes the target speeds themselves, a step every control period."""

    def __init__(self, model: mujoco.MjModel, rovers: RoverJoints, cfg: MujocoConfig) -> None:
        self.rovers = rovers
        self.cfg = cfg
        self.actuators = rovers.actuators  # [N, 2] left, right
        wheels = rovers.rover.wheels
        if wheels is None:
            raise ValueError("the go_to_goal controller needs the rover's wheels (RoverModel.wheels)")
        left, right = (model.body(f"rover0/{name}").id for name in wheels)
        self.track = float(model.body_pos[left, 1] - model.body_pos[right, 1])
        self.wheel_radius = float(model.geom_size[model.geom(f"rover0/{wheels[0]}").id, 0])
        self.goal = np.zeros((len(rovers.bodies), 2))
        dyn = model.actuator_dyntype[self.actuators]
        if (dyn == mujoco.mjtDyn.mjDYN_INTEGRATOR).all():
            self.ramped = True
            self.act = model.actuator_actadr[self.actuators]  # [N, 2] where each setpoint lives in data.act
        elif (dyn == mujoco.mjtDyn.mjDYN_NONE).all():
            self.ramped = False
            self.act = np.zeros((len(rovers.bodies), 0), dtype=np.int64)
        else:
            raise ValueError("the go_to_goal controller drives wheel actuators with integrator dynamics (ramped "
                             "speed setpoints) or none (plain velocity servos), not a mix or other dynamics")
        # The ramp rate must reach its target within the time the physics runs between two updates.
        self.period = cfg.control_substeps * float(model.opt.timestep)
        self.max_rate = cfg.wheel_accel / self.wheel_radius
        # v^2 = 2 a d braking curves, each motion with half of a wheel's acceleration: a / 2 for driving,
        # (a / 2) / (track / 2) for turning.
        self.brake = cfg.wheel_accel
        self.brake_turn = 2.0 * cfg.wheel_accel / self.track

    def set_goal(self, data: mujoco.MjData, setpoints: np.ndarray) -> None:
        """New goals [N, 2] (world x, y); the commands follow at once."""
        self.aim(setpoints)
        self.update(data)

    def aim(self, setpoints: np.ndarray) -> None:
        """New goals [N, 2] without commands yet (``commands`` computes them for many worlds at once)."""
        self.goal = setpoints.copy()

    @property
    def needs_updates(self) -> bool:
        return True

    def update(self, data: mujoco.MjData) -> None:
        """Commands from the current poses: ramp rates (ramped servos) or wheel speeds (plain servos)."""
        act = data.act[self.act] if self.ramped else None  # [N, 2]; plain servos have no activations ([N, 0])
        data.ctrl[self.actuators] = self.commands(data.xpos[self.rovers.bodies, :2], self.rovers.headings(data),
                                                  self.goal, act)

    def commands(self, pos: np.ndarray, yaw: np.ndarray, goal: np.ndarray, act: np.ndarray | None) -> np.ndarray:
        """Wheel commands [..., N, 2] from rover centres [..., N, 2], headings [..., N], goals [..., N, 2] and, for
        ramped servos, the wheels' current speed setpoints [..., N, 2]: element-wise, so one call over the stacked
        rovers of many worlds gives each world exactly what ``update`` gives it. NumPy arrays or any array API
        library's (``mjswarm.arrays``: the warp backend's device-resident state)."""
        cfg = self.cfg
        xp = namespace(pos)
        delta = goal - pos
        dist = xp.hypot(delta[..., 0], delta[..., 1])
        err = xp.atan2(delta[..., 1], delta[..., 0]) - yaw
        err = (err + np.pi) % (2 * np.pi) - np.pi
        # A goal behind the rover is reached driving backwards: turn by at most 90 degrees.
        backwards = xp.abs(err) > np.pi / 2
        err = xp.where(backwards, (err + 2 * np.pi) % (2 * np.pi) - np.pi, err)
        speed = xp.clip(cfg.drive_gain * dist, max=cfg.max_speed)
        turn = xp.clip(cfg.heading_gain * xp.abs(err), max=cfg.max_turn_rate)
        if self.ramped:
            # Never faster than the ramp can brake to a stop at the goal (half the wheel acceleration for
            # each motion): the P law alone overshoots under the ramp, and its commands then chatter.
            speed = xp.minimum(speed, xp.sqrt(self.brake * dist))
            turn = xp.minimum(turn, xp.sqrt(self.brake_turn * xp.abs(err)))
        speed = speed * xp.clip(xp.cos(err), min=0.0)
        speed = xp.where(backwards, -speed, speed)
        turn = xp.copysign(turn, err)
        arrived = dist < cfg.goal_tolerance
        speed[arrived] = 0.0
        turn[arrived] = 0.0
        half = 0.5 * self.track
        target = xp.stack([speed - turn * half, speed + turn * half], axis=-1) / self.wheel_radius  # rad/s
        if self.ramped:
            rate = (target - act) / self.period
            target = xp.clip(rate, min=-self.max_rate, max=self.max_rate)
        return target


Controller = SlideController | GoToGoalController

CONTROLLERS: dict[str, type[SlideController] | type[GoToGoalController]] = {
    "setpoint": SlideController,
    "go_to_goal": GoToGoalController,
}
"""The registry's controllers (``RoverModel.controller``)."""


def make_controller(model: mujoco.MjModel, rovers: RoverJoints, cfg: MujocoConfig) -> Controller:
    """The controller the rover registry names for ``cfg.rover``."""
    return CONTROLLERS[rovers.rover.controller](model, rovers, cfg)
