"""The MuJoCo LIDAR, through ``mj_multiRay`` (the analytic one is sensing/lidar.py): per-channel nearest
hits, the kinematic backend's semantics.

Each channel is one multi-ray call per rover restricted by geom group: rover shells (own body excluded),
target markers still uncollected (collected ones move to the never-sensed group), and rocks
plus walls, each cast in a model of its own (``mjswarm/envs/mujoco/ray_scene.py``). Beams are horizontal at
``beam_height`` and start at the rover centre.

On terrain (``env.mujoco.terrain.lidar``) the beams start ``beam_height`` above the ground under the
rover instead (``heights``): ``ground_relative`` casts them in the flat mirror scene (``World.lidar_view``),
``mast_plane`` in the terrain scene with the ground in the obstacle channel (``ground_hits``).
"""

from __future__ import annotations

from mjswarm.gl import select_gl_backend

select_gl_backend(strict=False)  # before mujoco is first imported: it binds its GL backend then

from collections.abc import Callable, Sequence  # noqa: E402

import mujoco  # noqa: E402
import numpy as np  # noqa: E402

from mjswarm.native_team import SERIAL, NativeTeam  # noqa: E402
from mjswarm.sensing.lidar import beam_directions  # noqa: E402
from mjswarm.sensing.native_rays import CULL, POSE, cast_worlds  # noqa: E402
from mjswarm.sensing.scene_index import GROUND, ROCK, ROVER, TARGET, WALL  # noqa: E402


def _groups(*groups: int) -> np.ndarray:
    mask = np.zeros(6, dtype=np.uint8)
    mask[list(groups)] = 1
    return mask


CHANNEL_GROUPS = (_groups(ROVER), _groups(TARGET), _groups(ROCK, WALL))
"""Geom groups cast against for the agents, targets and obstacles channels."""
MAST_PLANE_GROUPS = (_groups(ROVER), _groups(TARGET), _groups(ROCK, WALL, GROUND))
"""The same with the ground in the obstacle channel: terrain rising through the beam plane reads as obstacle."""


class RayChannel:
    """Where one channel's beams are cast: a model, its posed data and, per rover, the body its own beams skip
    (-1: none; its shell is not in this model). Built once per world and channel: it keeps the addresses the
    compiled casts take (``native_rays.cast_worlds``), its cull's included."""

    __slots__ = ("model", "data", "exclude", "cull", "model_address", "data_address", "cull_row")

    def __init__(self, model: mujoco.MjModel, data: mujoco.MjData, exclude: np.ndarray, cull: bool = False) -> None:
        self.model, self.data = model, data
        self.exclude = np.asarray(exclude, dtype=np.int32)
        self.cull = cull
        """Skip the cast of a rover none of whose channel geoms is within range: the planar distance from its beam
        origin to each geom's centre above range + the geom's bounding radius, the test by which mj_multiRay
        eliminates geoms anyway (planar <= 3-D distance), so the beams read nothing either way. Worth it for a few
        geoms that are often far (the other rovers)."""
        self.model_address, self.data_address = model._address, data._address
        arrays = (data.geom_xpos, model.geom_rbound, model.geom_group, model.geom_bodyid)
        self.cull_row = np.zeros(CULL, dtype=np.int64)
        """``native_rays.CULL``: the addresses of the arrays the cull reads (MjData and MjModel never move them)."""
        if cull:
            self.cull_row[:] = [*(a.ctypes.data for a in arrays), model.ngeom]


PosedWorld = tuple[Sequence[RayChannel], "np.ndarray | None", "np.ndarray | None"]
"""A world's channels, the ground height under each of its rovers (None: flat) and the pose row that poses its
rover channel before the casts (``native_rays.POSE``; None: posed already)."""


class RayLidar:
    """Casts every rover's beams, one ``mj_multiRay`` per rover and channel, all of them from one compiled loop
    (``native_rays``); distances are ``inf`` where nothing is hit."""

    def __init__(self, num_beams: int, max_range: float, beam_height: float, ground_hits: bool = False) -> None:
        self.num_beams = num_beams
        self.max_range = float(max_range)
        self.beam_height = float(beam_height)
        self.channel_groups = MAST_PLANE_GROUPS if ground_hits else CHANNEL_GROUPS
        dirs = beam_directions(num_beams)
        self._vec = np.zeros((num_beams, 3))
        self._vec[:, :2] = dirs
        self._vec = self._vec.ravel()
        self._groups = np.stack(self.channel_groups)

    def scan(self, channels: Sequence[RayChannel], positions: np.ndarray, ground: np.ndarray | None = None,
             pose: np.ndarray | None = None) -> np.ndarray:
        """[N, 3, B] hit distances from each rover centre, channel c cast in ``channels[c]`` against
        ``channel_groups[c]``, its rover channel posed first by ``pose`` (``native_rays.POSE``; None: kinematics up
        to date); beams at ``beam_height`` above z = 0, or above ``ground`` [N] (the height under each rover)."""
        return self.scan_worlds(lambda k: (channels, ground, pose), positions[None])[0]

    def scan_worlds(self, posed: Callable[[int], PosedWorld], positions: np.ndarray,
                    team: NativeTeam = SERIAL) -> np.ndarray:
        """[W, N, 3, B]: ``scan`` of W worlds (``posed(w)``: world w's channels, ground and pose row; ``positions``
        [W, N, 2]) in one native loop that holds no GIL (``native_rays.cast_worlds``), its worlds shared out among
        the ``team``'s threads; each world's rover channel is posed and culled in that loop, by the thread that
        casts it.

        Thread-safe for distinct data: the buffers are per call."""
        w, n = positions.shape[:2]
        c = len(self.channel_groups)
        models = np.zeros((w, c), dtype=np.intp)
        datas = np.zeros((w, c), dtype=np.intp)
        excludes = np.zeros((w, c, n), dtype=np.int32)
        culls = np.zeros((w, c, CULL), dtype=np.int64)
        poses = np.zeros((w, POSE), dtype=np.int64)
        origins = np.empty((w, n, 3))
        origins[..., :2] = positions
        origins[..., 2] = self.beam_height
        dist = np.empty((w, n, c, self.num_beams))
        geomid = np.empty((w, n, c, self.num_beams), dtype=np.int32)
        for k in range(w):
            channels, under, pose = posed(k)
            if len(channels) != c:
                raise ValueError(f"a LIDAR scan casts {c} channels, world {k} gave {len(channels)}")
            for j, ch in enumerate(channels):
                models[k, j], datas[k, j], excludes[k, j], culls[k, j] = (ch.model_address, ch.data_address,
                                                                          ch.exclude, ch.cull_row)
            if under is not None:
                origins[k, :, 2] += under
            if pose is not None:
                poses[k] = pose
        # flg_static=1: rocks, walls and markers live on the world body
        team.run(cast_worlds, models, datas, self._groups, excludes, culls, poses, origins, self._vec, self.max_range,
                 geomid, dist)
        return np.where(geomid >= 0, dist, np.inf)
