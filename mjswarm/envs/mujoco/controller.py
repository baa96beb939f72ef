"""Low-level controllers: turn guidance setpoints (world x, y per rover) into actuator commands.

``setpoint`` (the slide rover): the position actuators are the controller; the command is the
setpoint itself. ``go_to_goal`` (differential drive): distance and heading P control, driving
backwards when the goal lies behind, writes wheel speeds, updated every ``control_period``.
The rover registry (``mjswarm/envs/rovers.py``) names each rover's controller.
"""

from __future__ import annotations

import mujoco
import numpy as np

from mjswarm.envs.mujoco.rover import RoverJoints
from mjswarm.envs.mujoco_config import MujocoConfig


class SlideController:
    """Position servos per axis: ctrl = setpoint in joint coordinates."""

    def __init__(self, model: mujoco.MjModel, rovers: RoverJoints, cfg: MujocoConfig) -> None:
        self.rovers = rovers
        self.actuators = rovers.actuators.ravel()

    def set_goal(self, data: mujoco.MjData, setpoints: np.ndarray) -> None:
        data.ctrl[self.actuators] = (setpoints - self.rovers.home[:, :2]).ravel()

    def update(self, data: mujoco.MjData) -> None:
        """Nothing to do between guidance steps: the servos hold the setpoint."""

    @property
    def needs_updates(self) -> bool:
        return False


class GoToGoalController:
    """Heading + distance P controller for a differential-drive rover."""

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

    def set_goal(self, data: mujoco.MjData, setpoints: np.ndarray) -> None:
        self.goal = setpoints.copy()
        self.update(data)

    @property
    def needs_updates(self) -> bool:
        return True

    def update(self, data: mujoco.MjData) -> None:
        cfg = self.cfg
        pos = data.xpos[self.rovers.bodies, :2]
        yaw = self.rovers.headings(data)
        delta = self.goal - pos
        dist = np.hypot(delta[:, 0], delta[:, 1])
        err = np.arctan2(delta[:, 1], delta[:, 0]) - yaw
        err = (err + np.pi) % (2 * np.pi) - np.pi
        # A goal behind the rover is reached driving backwards: turn by at most 90 degrees.
        backwards = np.abs(err) > np.pi / 2
        err = np.where(backwards, (err + 2 * np.pi) % (2 * np.pi) - np.pi, err)
        sign = np.where(backwards, -1.0, 1.0)
        speed = sign * np.minimum(cfg.drive_gain * dist, cfg.max_speed) * np.maximum(np.cos(err), 0.0)
        turn = np.clip(cfg.heading_gain * err, -cfg.max_turn_rate, cfg.max_turn_rate)
        arrived = dist < cfg.goal_tolerance
        speed = np.where(arrived, 0.0, speed)
        turn = np.where(arrived, 0.0, turn)
        half = 0.5 * self.track
        data.ctrl[self.actuators[:, 0]] = (speed - turn * half) / self.wheel_radius
        data.ctrl[self.actuators[:, 1]] = (speed + turn * half) / self.wheel_radius


Controller = SlideController | GoToGoalController

CONTROLLERS: dict[str, type[SlideController] | type[GoToGoalController]] = {
    "setpoint": SlideController,
    "go_to_goal": GoToGoalController,
}
"""The registry's controllers (``RoverModel.controller``)."""


def make_controller(model: mujoco.MjModel, rovers: RoverJoints, cfg: MujocoConfig) -> Controller:
    """The controller the rover registry names for ``cfg.rover``."""
    return CONTROLLERS[rovers.rover.controller](model, rovers, cfg)
