"""The warp backend's contact flags per guidance step, gathered on the Warp device after every physics step."""

from __future__ import annotations

from typing import Any

import mujoco
import numpy as np


class ContactFlags:
    """The guidance step's contact flags, gathered on the Warp device after every physics step (zero-copy torch
    views of MuJoCo Warp's data, no host transfer until ``read``): which rovers touched a rock or wall, and which
    rover pairs touched. A shell's contacts beyond its obstacle contacts are with other shells (the mujoco
    backend's rule): where exactly two rovers of a world have such contacts they touched each other; among three
    or more, the pairs whose shells reach each other in the poses the contacts were found in (the physics step's
    start), where the mujoco backend asks MuJoCo's signed distance, which MuJoCo Warp offers per pair only inside
    its collision pipeline."""

    def __init__(self, wp: Any, data: Any, index: Any, model: mujoco.MjModel) -> None:
        import torch

        self.torch = torch
        self.sensors = wp.to_torch(data.sensordata)  # [E, nsensordata]: the buffer each step rewrites
        self.xpos = wp.to_torch(data.xpos)  # [E, nbody, 3]
        device = self.sensors.device
        self.obstacle_sensors = torch.as_tensor(index.obstacle_sensors, device=device)
        self.shell_sensors = torch.as_tensor(index.shell_sensors, device=device)
        self.bodies = torch.as_tensor(index.rovers.bodies, device=device)
        shells = index.rovers.shells
        reach = torch.as_tensor(model.geom_size[shells, 0] + model.geom_margin[shells] + 1e-3, device=device)
        self.reach = (reach[:, None] + reach[None, :]).to(self.xpos.dtype)
        """[N, N] how near two rovers' centres come when their upright cylinder shells touch: radii, contact
        margins and 1 mm for float32 poses."""
        e, n = self.sensors.shape[0], len(shells)
        self.obstacle = torch.zeros(e, n, dtype=torch.bool, device=device)
        self.pairs = torch.zeros(e, n, n, dtype=torch.bool, device=device)
        self.upper = torch.triu(torch.ones(n, n, dtype=torch.bool, device=device), diagonal=1)

    def clear(self) -> None:
        self.obstacle.zero_()
        self.pairs.zero_()

    def add_step(self) -> None:
        """Fold in the contacts of the physics step just taken."""
        obstacle = self.sensors[:, self.obstacle_sensors]
        self.obstacle |= obstacle > 0
        rover = self.sensors[:, self.shell_sensors] > obstacle  # [E, N]
        both = rover[:, :, None] & rover[:, None, :] & self.upper
        xy = self.xpos[:, self.bodies, :2]
        near = self.torch.cdist(xy, xy) <= self.reach
        two = (rover.sum(dim=1) == 2)[:, None, None]
        self.pairs |= both & (two | near)

    def read(self, on_device: bool = False) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """([E, N] obstacle contact, [E, N] rover contact, [E] touching pairs) of the steps since ``clear``: NumPy
        arrays, or tensors on the Warp device (``on_device``)."""
        if on_device:
            pairs = self.pairs
            agent = pairs.any(dim=2) | pairs.any(dim=1)
            return self.obstacle.clone(), agent, pairs.sum(dim=(1, 2)).to(self.torch.int64)
        pairs = self.pairs.cpu().numpy()
        agent = pairs.any(axis=2) | pairs.any(axis=1)
        return self.obstacle.cpu().numpy(), agent, pairs.sum(axis=(1, 2)).astype(np.int64)
