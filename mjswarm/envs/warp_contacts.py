"""The warp backend's contact flags per guidance step, gathered on the Warp device after every physics step."""

from __future__ import annotations

import functools
from typing import Any

import mujoco
import numpy as np


@functools.cache
def _fold_kernel(wp: Any) -> Any:
    """The Warp kernel folding one physics step's contacts into the flags, one thread per world (``ContactFlags``);
    built on first use, once Warp is configured (``warp_env._warp``)."""

    @wp.kernel
    def fold_contacts(sensors: wp.array2d(dtype=float), xpos: wp.array2d(dtype=wp.vec3),
                      obstacle_sensors: wp.array(dtype=int), shell_sensors: wp.array(dtype=int),
                      bodies: wp.array(dtype=int), reach: wp.array2d(dtype=float),
                      obstacle: wp.array2d(dtype=wp.bool), pairs: wp.array3d(dtype=wp.bool)):
        w = wp.tid()
        n = bodies.shape[0]
        touching = wp.int32(0)  # rovers whose shells have contacts beyond their obstacle contacts
        for i in range(n):
            o = sensors[w, obstacle_sensors[i]]
            if o > 0.0:
                obstacle[w, i] = True
            if sensors[w, shell_sensors[i]] > o:
                touching += 1
        for i in range(n):
            if sensors[w, shell_sensors[i]] > sensors[w, obstacle_sensors[i]]:
                a = xpos[w, bodies[i]]
                for j in range(i + 1, n):
                    if sensors[w, shell_sensors[j]] > sensors[w, obstacle_sensors[j]]:
                        b = xpos[w, bodies[j]]
                        dx = a[0] - b[0]
                        dy = a[1] - b[1]
                        if touching == 2 or wp.sqrt(dx * dx + dy * dy) <= reach[i, j]:
                            pairs[w, i, j] = True

    return fold_contacts


class ContactFlags:
    """The guidance step's contact flags, gathered on the Warp device after every physics step by one Warp kernel
    (no host transfer until ``read``, and recordable in a graph: ``warp_graphs``): which rovers touched a rock or
    wall, and which rover pairs touched. A shell's contacts beyond its obstacle contacts are with other shells (the
    mujoco backend's rule): where exactly two rovers of a world have such contacts they touched each other; among
    three or more, the pairs whose shells reach each other in the poses the contacts were found in (the physics
    step's start), where the mujoco backend asks MuJoCo's signed distance, which MuJoCo Warp offers per pair only
    inside its collision pipeline."""

    def __init__(self, wp: Any, data: Any, index: Any, model: mujoco.MjModel) -> None:
        import torch

        self.torch, self.wp = torch, wp
        self._kernel = _fold_kernel(wp)
        device = data.sensordata.device
        shells = index.rovers.shells
        e, n = data.sensordata.shape[0], len(shells)
        reach = model.geom_size[shells, 0] + model.geom_margin[shells] + 1e-3
        """How near two rovers' centres come when their upright cylinder shells touch: radii, contact margins and
        1 mm for float32 poses."""

        def ints(values) -> Any:
            return wp.array(np.asarray(values, dtype=np.int32), dtype=int, device=device)

        self._obstacle = wp.zeros((e, n), dtype=wp.bool, device=device)
        self._pairs = wp.zeros((e, n, n), dtype=wp.bool, device=device)
        self._inputs = [data.sensordata, data.xpos, ints(index.obstacle_sensors), ints(index.shell_sensors),
                        ints(index.rovers.bodies),
                        wp.array((reach[:, None] + reach[None, :]).astype(np.float32), dtype=float, device=device)]
        self.obstacle, self.pairs = wp.to_torch(self._obstacle), wp.to_torch(self._pairs)
        """[E, N] and [E, N, N] torch views of the flags (upper triangle: i < j)."""

    def clear(self) -> None:
        self.obstacle.zero_()
        self.pairs.zero_()

    def add_step(self) -> None:
        """Fold in the contacts of the physics step just taken (one Warp launch)."""
        self.wp.launch(self._kernel, dim=self._obstacle.shape[0], inputs=self._inputs,
                       outputs=[self._obstacle, self._pairs])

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
