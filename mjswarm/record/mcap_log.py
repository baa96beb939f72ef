"""MCAP logs of episodes in Foxglove's standard schemas, readable even when the writer was killed.

Topics (frame ``map``; one ``rover<i>`` frame per rover, axis-aligned with the map so beam angles
keep the environment's convention - from +x, counter-clockwise):

- ``/scene/static``  foxglove.SceneUpdate: walls and rocks (at the start of each episode)
- ``/scene/targets`` foxglove.SceneUpdate: the targets still uncollected (every step)
- ``/scene/rovers``  foxglove.SceneUpdate: rover discs (every step)
- ``/rovers/poses``  foxglove.PosesInFrame: every rover's pose (every step)
- ``/tf``            foxglove.FrameTransforms: map -> rover<i> (every step)
- ``/rover<i>/lidar`` foxglove.LaserScan: nearest hit of any class per beam, intensity = class
  (0 agent, 1 target, 2 obstacle, 3 nothing in range - then the range is the LIDAR's range)
- ``/rewards``, ``/metrics``, ``/episode``: JSON (per-rover rewards; swarm counters; episode summary)

Log times are simulation time: (episode offset + step) x guidance period. Chunks are small and
flushed every step, so a killed writer loses at most the step in progress.
"""

from __future__ import annotations

import math
import struct
from collections.abc import Iterable, Iterator
from pathlib import Path

import numpy as np

from mjswarm.record.episode import EpisodeRecord
from mjswarm.record.style import ROCK_RGBA, ROVER_HEIGHT, TARGET_RGBA, WALL_RGBA, rover_colours

CHUNK_SIZE = 64 * 1024
CLASS_MISS = 3


def _ns(seconds: float) -> int:
    return int(round(seconds * 1e9))


class McapEpisodeLogger:
    """Stream episodes into one MCAP file: ``log_state`` per step, ``end_episode`` after each."""

    def __init__(self, path: str | Path, num_agents: int, overwrite: bool = True) -> None:
        import foxglove
        from foxglove import channels as ch
        from foxglove.mcap import MCAPWriteOptions

        self.path = Path(path)
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self._ctx = foxglove.Context()  # private: other writers in this process do not see our channels
        options = MCAPWriteOptions(chunk_size=CHUNK_SIZE, compression=None)
        self._writer = foxglove.open_mcap(self.path, allow_overwrite=overwrite, context=self._ctx,
                                          writer_options=options)
        c = self._ctx
        self._static = ch.SceneUpdateChannel("/scene/static", context=c)
        self._targets = ch.SceneUpdateChannel("/scene/targets", context=c)
        self._rovers = ch.SceneUpdateChannel("/scene/rovers", context=c)
        self._poses = ch.PosesInFrameChannel("/rovers/poses", context=c)
        self._tf = ch.FrameTransformsChannel("/tf", context=c)
        self._lidar = [ch.LaserScanChannel(f"/rover{i}/lidar", context=c) for i in range(num_agents)]
        self._rewards = _json_channel("/rewards", "mjswarm.Rewards", _REWARD_SCHEMA, c)
        self._metrics = _json_channel("/metrics", "mjswarm.Metrics", _METRIC_SCHEMA, c)
        self._episode = _json_channel("/episode", "mjswarm.Episode", {"type": "object"}, c)
        self.num_agents = num_agents
        self.offset = 0.0
        """Simulation time at which the current episode started (episodes follow each other)."""
        self.episodes = 0

    # ------------------------------------------------------------------ messages
    def log_record(self, record: EpisodeRecord) -> None:
        """Log a whole recorded episode (every state, then its summary)."""
        if record.num_agents != self.num_agents:
            raise ValueError(f"logger was opened for {self.num_agents} rovers, the episode has {record.num_agents}")
        headings = record.headings()
        for t in range(record.steps + 1):
            self.log_state(record, t, headings[t])
        self.end_episode(record)

    def log_state(self, record: EpisodeRecord, t: int, heading: np.ndarray) -> None:
        """Everything about state ``t`` of ``record`` (``t`` = 0 also logs the static scene)."""
        from foxglove.messages import FrameTransform, FrameTransforms, PosesInFrame, SceneUpdate

        now = self.offset + record.time(t)
        stamp, log_time = _stamp(now), _ns(now)
        if t == 0:
            self._static.log(SceneUpdate(entities=[_static_entity(record, stamp)]), log_time=log_time)
        self._targets.log(SceneUpdate(entities=[_target_entity(record, t, stamp)]), log_time=log_time)
        self._rovers.log(SceneUpdate(entities=[_rover_entity(record, t, heading, stamp)]), log_time=log_time)
        poses = [_pose(p, a) for p, a in zip(record.positions[t], heading)]
        self._poses.log(PosesInFrame(timestamp=stamp, frame_id="map", poses=poses), log_time=log_time)
        transforms = [
            FrameTransform(timestamp=stamp, parent_frame_id="map", child_frame_id=f"rover{i}",
                           translation=_vec(p[0], p[1], 0.0), rotation=_quat(0.0))
            for i, p in enumerate(record.positions[t])
        ]
        self._tf.log(FrameTransforms(transforms=transforms), log_time=log_time)
        for i, channel in enumerate(self._lidar):
            channel.log(_scan(record, t, i, stamp), log_time=log_time)
        if t > 0:
            s = t - 1
            self._rewards.log({
                "step": t, "time": now, "rewards": record.rewards[s].tolist(),
                "found": record.found[s].tolist(), "collided": record.collided[s].astype(int).tolist(),
            }, log_time=log_time)
        self._metrics.log({
            "step": t, "time": now,
            "targets_found": record.found_by(t),
            "targets_total": record.total_targets,
            "targets_remaining": int(record.alive[t].sum()),
            "agent_collisions": int(record.agent_collisions[:t].sum()),
            "obstacle_collisions": int(record.obstacle_collisions[:t].sum()),
            "return": float(record.rewards[:t].sum()),
        }, log_time=log_time)
        self._writer.flush()  # closes the chunk: a killed writer keeps everything up to here

    def end_episode(self, record: EpisodeRecord) -> None:
        """Log the episode summary and move the clock past it."""
        now = self.offset + record.time(record.steps)
        self._episode.log({
            "episode": self.episodes, "seed": record.seed, "steps": record.steps,
            "targets_found": record.found_by(record.steps), "targets_total": record.total_targets,
            "return": float(record.rewards.sum()),
            "agent_collisions": int(record.agent_collisions.sum()),
            "obstacle_collisions": int(record.obstacle_collisions.sum()),
        }, log_time=_ns(now))
        self._writer.flush()
        self.offset = now + record.time(1)
        self.episodes += 1

    def close(self) -> None:
        self._writer.close()

    def __enter__(self) -> McapEpisodeLogger:
        return self

    def __exit__(self, *exc) -> None:
        self.close()


def write_episodes_mcap(records: Iterable[EpisodeRecord], path: str | Path) -> Path:
    """Log ``records`` one after another into a new MCAP file at ``path``."""
    records = list(records)
    if not records:
        raise ValueError("write_episodes_mcap needs at least one episode")
    with McapEpisodeLogger(path, records[0].num_agents) as log:
        for record in records:
            log.log_record(record)
    return Path(path)


def read_mcap_messages(path: str | Path) -> Iterator[tuple[str, str, int, bytes]]:
    """(topic, schema name, log time ns, data) of every message, in file order.

    Uses the non-seeking stream reader, which needs no summary section: a file whose writer was
    killed yields every message of its complete chunks and stops at the truncated record (file order:
    sorting by log time would buffer everything and lose it all at the truncation).
    """
    from mcap.exceptions import EndOfFile, McapError
    from mcap.reader import NonSeekingReader

    count = 0
    with open(path, "rb") as f:
        reader = NonSeekingReader(f)
        try:
            for schema, channel, message in reader.iter_messages(log_time_order=False):
                yield channel.topic, schema.name if schema else "", message.log_time, message.data
                count += 1
        except EndOfFile:
            return
        except (McapError, struct.error, ValueError):  # a record cut short, or a chunk the killed writer
            pass  # never finished (its length still 0xFFFF...): parse what is there
    for i, item in enumerate(_lenient_messages(Path(path).read_bytes())):
        if i >= count:
            yield item


def _lenient_messages(data: bytes) -> Iterator[tuple[str, str, int, bytes]]:
    """Messages of an uncompressed MCAP file, chunks included, up to the first record cut short: what a
    killed writer left (``mcap recover`` does the same for Foxglove, see docs/workers.md)."""
    schemas: dict[int, str] = {}
    channels: dict[int, tuple[str, int]] = {}

    def string(buf: bytes, at: int) -> tuple[str, int]:
        (n,) = struct.unpack_from("<I", buf, at)
        return buf[at + 4:at + 4 + n].decode("utf-8", "replace"), at + 4 + n

    def records(buf: bytes, at: int) -> Iterator[tuple[str, str, int, bytes]]:
        while at + 9 <= len(buf):
            op, length = buf[at], struct.unpack_from("<Q", buf, at + 1)[0]
            body = buf[at + 9:at + 9 + length]
            if op == 0x06:  # chunk: its records run to the end of what was written when the length is unset
                pos = 8 + 8 + 8 + 4
                if len(body) < pos + 4:
                    return
                compression, pos = string(body, pos)
                if compression:
                    return
                yield from records(body, pos + 8)
            elif length > len(buf) - at - 9:
                return  # cut short
            elif op == 0x03:
                (sid,) = struct.unpack_from("<H", body, 0)
                schemas[sid] = string(body, 2)[0]
            elif op == 0x04:
                cid, sid = struct.unpack_from("<HH", body, 0)
                channels[cid] = (string(body, 4)[0], sid)
            elif op == 0x05:
                cid, _, log_time = struct.unpack_from("<HIQ", body, 0)
                topic, sid = channels.get(cid, ("", 0))
                yield topic, schemas.get(sid, ""), log_time, bytes(body[22:])
            at += 9 + length

    try:
        yield from records(data, 8)
    except struct.error:
        return


# ---------------------------------------------------------------------- builders
_REWARD_SCHEMA = {
    "type": "object",
    "properties": {
        "step": {"type": "integer"}, "time": {"type": "number"},
        "rewards": {"type": "array", "items": {"type": "number"}},
        "found": {"type": "array", "items": {"type": "integer"}},
        "collided": {"type": "array", "items": {"type": "integer"}},
    },
}
_METRIC_SCHEMA = {
    "type": "object",
    "properties": {k: {"type": "number"} for k in (
        "step", "time", "targets_found", "targets_total", "targets_remaining",
        "agent_collisions", "obstacle_collisions", "return")},
}


def _json_channel(topic: str, name: str, schema: dict, context):
    """A JSON channel whose schema has a readable name (Foxglove's plot panel reads its fields)."""
    import json

    import foxglove

    return foxglove.Channel(topic, schema=foxglove.Schema(name=name, encoding="jsonschema",
                                                          data=json.dumps(schema).encode()),
                            message_encoding="json", context=context)


def _stamp(seconds: float):
    from foxglove.messages import Timestamp

    sec = int(math.floor(seconds))
    return Timestamp(sec, int(round((seconds - sec) * 1e9)))


def _vec(x: float, y: float, z: float):
    from foxglove.messages import Vector3

    return Vector3(x=float(x), y=float(y), z=float(z))


def _quat(yaw: float):
    from foxglove.messages import Quaternion

    return Quaternion(x=0.0, y=0.0, z=math.sin(yaw / 2), w=math.cos(yaw / 2))


def _pose(xy, yaw: float, z: float = 0.0):
    from foxglove.messages import Pose

    return Pose(position=_vec(xy[0], xy[1], z), orientation=_quat(float(yaw)))


def _colour(rgba) -> object:
    from foxglove.messages import Color

    r, g, b, a = (float(v) for v in rgba)
    return Color(r=r, g=g, b=b, a=a)


def _static_entity(record: EpisodeRecord, stamp):
    from foxglove.messages import CubePrimitive, SceneEntity

    p = record.params
    height = float(p.get("rock_height", 1.5))
    t = float(p.get("wall_thickness", 1.0))
    w, h = record.layout.map_size
    cubes = []
    for x, y, sx, sy in ((w / 2, -t / 2, w + 2 * t, t), (w / 2, h + t / 2, w + 2 * t, t),
                         (-t / 2, h / 2, t, h), (w + t / 2, h / 2, t, h)):
        cubes.append(CubePrimitive(pose=_pose((x, y), 0.0, height / 2), size=_vec(sx, sy, height),
                                   color=_colour(WALL_RGBA)))
    for x0, y0, x1, y1 in record.layout.obstacles:
        cubes.append(CubePrimitive(pose=_pose(((x0 + x1) / 2, (y0 + y1) / 2), 0.0, height / 2),
                                   size=_vec(x1 - x0, y1 - y0, height), color=_colour(ROCK_RGBA)))
    return SceneEntity(timestamp=stamp, frame_id="map", id="rocks", cubes=cubes)


def _target_entity(record: EpisodeRecord, t: int, stamp):
    from foxglove.messages import CylinderPrimitive, SceneEntity

    p = record.params
    d = 2 * float(p.get("target_radius", 1.0)) * 0.6
    height = float(p.get("marker_height", 0.8))
    live = record.layout.targets[record.alive[t]]
    cylinders = [
        CylinderPrimitive(pose=_pose(xy, 0.0, height / 2), size=_vec(d, d, height), bottom_scale=1.0, top_scale=1.0,
                          color=_colour(TARGET_RGBA))
        for xy in live
    ]
    return SceneEntity(timestamp=stamp, frame_id="map", id="targets", cylinders=cylinders)


def _rover_entity(record: EpisodeRecord, t: int, heading: np.ndarray, stamp):
    from foxglove.messages import CylinderPrimitive, SceneEntity

    d = 2 * float(record.params.get("rover_radius", 1.05))
    colours = rover_colours(record.num_agents)
    cylinders = [
        CylinderPrimitive(pose=_pose(xy, yaw, ROVER_HEIGHT / 2), size=_vec(d, d, ROVER_HEIGHT), bottom_scale=1.0,
                          top_scale=1.0, color=_colour(c))
        for xy, yaw, c in zip(record.positions[t], heading, colours)
    ]
    return SceneEntity(timestamp=stamp, frame_id="map", id="rovers", cylinders=cylinders)


def _scan(record: EpisodeRecord, t: int, rover: int, stamp):
    from foxglove.messages import LaserScan

    hits = record.scan(t, rover)  # [3, B] metres
    rng = float(record.params["lidar_range"])
    nearest = hits.min(axis=0)
    cls = np.where(nearest < rng * (1 - 1e-6), hits.argmin(axis=0), CLASS_MISS)
    beams = hits.shape[1]
    return LaserScan(timestamp=stamp, frame_id=f"rover{rover}", pose=_pose((0.0, 0.0), 0.0, 0.4),
                     start_angle=0.0, end_angle=2 * math.pi * (beams - 1) / beams,
                     ranges=nearest.astype(float).tolist(), intensities=cls.astype(float).tolist())
