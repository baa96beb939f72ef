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
from dataclasses import dataclass, field  # noqa: E402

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


ROVERS_CHANNEL, TARGETS_CHANNEL, OBSTACLES_CHANNEL = range(3)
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


@dataclass
class CastRows:
    """Where each of W worlds casts, as the compiled casts take it (``RayLidar.rows``): per world and channel the
    model and data addresses, the body each rover's beams skip and the cull's addresses; per world the pose row of
    its rover channel (``native_rays.POSE``; zeros: posed already)."""

    models: np.ndarray
    """[W, C] intp."""
    datas: np.ndarray
    """[W, C] intp."""
    excludes: np.ndarray
    """[W, C, N] int32."""
    culls: np.ndarray
    """[W, C, CULL] int64."""
    poses: np.ndarray
    """[W, POSE] int64."""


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
        rows = self.rows([(channels, pose)], len(positions))
        return self.cast(rows, positions[None], None if ground is None else ground[None])[0]

    def rows(self, worlds: Sequence[tuple[Sequence[RayChannel], np.ndarray | None]], num_rovers: int) -> CastRows:
        """The ``CastRows`` of W worlds of ``num_rovers`` rovers, each given as (its channels, its pose row or None):
        they hold for as long as the worlds' models and data live, so a caller may keep them from scan to scan."""
        w, c = len(worlds), len(self.channel_groups)
        rows = CastRows(np.zeros((w, c), dtype=np.intp), np.zeros((w, c), dtype=np.intp),
                        np.zeros((w, c, num_rovers), dtype=np.int32), np.zeros((w, c, CULL), dtype=np.int64),
                        np.zeros((w, POSE), dtype=np.int64))
        for k, (channels, pose) in enumerate(worlds):
            if len(channels) != c:
                raise ValueError(f"a LIDAR scan casts {c} channels, world {k} gave {len(channels)}")
            for j, ch in enumerate(channels):
                rows.models[k, j], rows.datas[k, j] = ch.model_address, ch.data_address
                rows.excludes[k, j], rows.culls[k, j] = ch.exclude, ch.cull_row
            if pose is not None:
                rows.poses[k] = pose
        return rows

    def cast(self, rows: CastRows, positions: np.ndarray, ground: np.ndarray | None = None,
             team: NativeTeam = SERIAL) -> np.ndarray:
        """[W, N, 3, B]: ``scan`` of the W worlds of ``rows`` with rovers at ``positions`` [W, N, 2] (``ground``
        [W, N] or None), in one native loop that holds no GIL (``native_rays.cast_worlds``), its worlds shared out
        among the ``team``'s threads; each world's rover channel is posed and culled in that loop, by the thread
        that casts it.

        Thread-safe for distinct data: the buffers are per call."""
        return self.start(rows, positions, ground, team).finish()

    def start(self, rows: CastRows, positions: np.ndarray, ground: np.ndarray | None = None,
              team: NativeTeam = SERIAL, channels: Sequence[int] | None = None) -> Cast:
        """``cast`` begun on the team's helpers (``NativeTeam.start``) for ``channels`` only, the rest cast when
        ``Cast.finish`` is called: the caller's Python may run meanwhile, provided it changes nothing those channels
        cast in. All channels (None): cast here and now, ``finish`` only returns them."""
        w, n = positions.shape[:2]
        origins = np.empty((w, n, 3))
        origins[..., :2] = positions
        origins[..., 2] = self.beam_height
        if ground is not None:
            origins[..., 2] += ground
        dist = np.empty((w, n, len(self.channel_groups), self.num_beams))
        every = range(len(self.channel_groups))
        first = sorted(every if channels is None else channels)
        cast = Cast(self, rows, origins, np.empty(dist.shape, dtype=np.int32), dist, team,
                    [c for c in every if c not in first])
        # with nothing left for later there is nothing to overlap: a plain run, no wait for the helpers to enter
        cast.run(first, team.start if cast.left else team.run)
        return cast


@dataclass
class Cast:
    """A batch's casts under way (``RayLidar.start``)."""

    lidar: RayLidar
    rows: CastRows
    origins: np.ndarray
    geomid: np.ndarray
    dist: np.ndarray
    team: NativeTeam
    left: list[int] = field(default_factory=list)
    """The channels not cast yet."""

    def run(self, channels: Sequence[int], begin: Callable[..., None]) -> None:
        """Cast ``channels`` through ``begin`` (the team's ``start`` or ``run``)."""
        lidar, rows = self.lidar, self.rows
        # flg_static=1: rocks, walls and markers live on the world body
        begin(cast_worlds, rows.models, rows.datas, lidar._groups, rows.excludes, rows.culls, rows.poses, self.origins,
              lidar._vec, lidar.max_range, np.array(channels, dtype=np.int64), self.geomid, self.dist)

    def finish(self) -> np.ndarray:
        """[W, N, 3, B]: the started casts joined, the channels left cast, distances ``inf`` where nothing is hit."""
        self.team.join()
        left, self.left = self.left, []
        if left:
            self.run(left, self.team.run)
        return np.where(self.geomid >= 0, self.dist, np.inf)
