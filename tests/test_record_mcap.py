"""MCAP logs: Foxglove schemas, topics, counts, simulation-time stamps, and a killed writer's file."""

from __future__ import annotations

import collections
import io
import json
import os
import signal
import subprocess
import sys
from pathlib import Path

import numpy as np
from mcap.reader import make_reader

from mjswarm.envs import make_env
from mjswarm.layout import LayoutConfig
from mjswarm.policies import RandomPolicy
from mjswarm.record.episode import run_episode
from mjswarm.record.mcap_log import read_mcap_messages, write_episodes_mcap
from tests.helpers import small_env_config

ROOT = Path(__file__).resolve().parents[1]
PER_STATE = {
    "/scene/targets": "foxglove.SceneUpdate",
    "/scene/rovers": "foxglove.SceneUpdate",
    "/rovers/poses": "foxglove.PosesInFrame",
    "/tf": "foxglove.FrameTransforms",
    "/metrics": "mjswarm.Metrics",
}


def _records(steps=(4, 6), num_agents=3):
    cfg = small_env_config(num_agents=num_agents, max_steps=max(steps), occupancy_grid=False,
                           layout=LayoutConfig(mode="rich", num_targets=25, num_obstacles=4))
    env = make_env(cfg, autoreset=False)
    policy = RandomPolicy(2.0, seed=0)
    return [run_episode(env, policy.act, seed=k, max_steps=s) for k, s in enumerate(steps)]


class _Pipe(io.RawIOBase):
    """A non-seekable view of a file, so make_reader picks the stream reader."""

    def __init__(self, f) -> None:
        self.f = f

    def readable(self) -> bool:
        return True

    def readinto(self, b) -> int:
        return self.f.readinto(b)


def test_topics_schemas_counts_and_times(tmp_path):
    records = _records()
    path = write_episodes_mcap(records, tmp_path / "eval.mcap")
    with open(path, "rb") as f:
        reader = make_reader(f)
        summary = reader.get_summary()
        topics = {c.topic: summary.schemas[c.schema_id].name for c in summary.channels.values()}
        messages = [(c.topic, m.log_time, m.data) for _, c, m in reader.iter_messages(log_time_order=False)]
    states = sum(r.steps + 1 for r in records)
    for topic, schema in PER_STATE.items():
        assert topics[topic] == schema
    for i in range(3):
        assert topics[f"/rover{i}/lidar"] == "foxglove.LaserScan"
    assert topics["/scene/static"] == "foxglove.SceneUpdate"
    counts = collections.Counter(t for t, _, _ in messages)
    assert all(counts[t] == states for t in PER_STATE) and counts["/rover2/lidar"] == states
    assert counts["/scene/static"] == 2 and counts["/episode"] == 2
    assert counts["/rewards"] == sum(r.steps for r in records)
    times = [t for _, t, _ in messages]
    assert times == sorted(times), "log times never go backwards"
    metric_times = [t for topic, t, _ in messages if topic == "/metrics"]
    period = records[0].params["guidance_period"]
    first = [round(k * period * 1e9) for k in range(records[0].steps + 1)]
    assert metric_times[: len(first)] == first, "stamps are step x guidance period"
    assert metric_times[len(first)] > first[-1], "the second episode follows the first"
    last = json.loads([d for topic, _, d in messages if topic == "/metrics"][-1])
    assert last["targets_found"] == records[1].found_by(records[1].steps)
    assert last["targets_total"] == records[1].total_targets


def _decode(schema, data: bytes):
    """Decode a protobuf message with the FileDescriptorSet stored in its MCAP schema."""
    from google.protobuf import descriptor_pb2, descriptor_pool, message_factory

    pool = descriptor_pool.DescriptorPool()
    for fd in descriptor_pb2.FileDescriptorSet.FromString(schema.data).file:
        pool.Add(fd)
    return message_factory.GetMessageClass(pool.FindMessageTypeByName(schema.name)).FromString(data)


def test_lidar_and_poses_content(tmp_path):
    record = _records(steps=(3,))[0]
    path = write_episodes_mcap([record], tmp_path / "scan.mcap")
    with open(path, "rb") as f:
        msgs = list(make_reader(f).iter_messages(topics=["/rover1/lidar", "/rovers/poses"]))
    scans = [_decode(s, m.data) for s, c, m in msgs if c.topic == "/rover1/lidar"]
    poses = [_decode(s, m.data) for s, c, m in msgs if c.topic == "/rovers/poses"]
    assert len(scans) == len(poses) == 4
    scan, expected = scans[-1], record.scan(3, 1)
    beams = record.params["lidar_beams"]
    assert scan.frame_id == "rover1" and len(scan.ranges) == beams
    np.testing.assert_allclose(scan.ranges, expected.min(axis=0), rtol=1e-5)
    hit = expected.min(axis=0) < record.params["lidar_range"] * (1 - 1e-6)
    np.testing.assert_array_equal(np.array(scan.intensities)[hit], expected.argmin(axis=0)[hit])
    assert set(np.array(scan.intensities)[~hit]) <= {3.0}
    assert abs(scan.end_angle - 2 * np.pi * (beams - 1) / beams) < 1e-9
    assert scan.timestamp.seconds + scan.timestamp.nanos * 1e-9 == record.time(3)
    last = poses[-1]
    assert last.frame_id == "map" and len(last.poses) == 3
    np.testing.assert_allclose([[p.position.x, p.position.y] for p in last.poses], record.positions[3])


WRITER = """
import sys, time
import numpy as np
from mjswarm.envs import make_env
from mjswarm.record.episode import run_episode
from mjswarm.record.mcap_log import McapEpisodeLogger
from mjswarm.policies import RandomPolicy
sys.path.insert(0, {root!r})
from tests.helpers import small_env_config
env = make_env(small_env_config(num_agents=2, max_steps=5, occupancy_grid=False), autoreset=False)
record = run_episode(env, RandomPolicy(2.0).act, seed=0)
log = McapEpisodeLogger(sys.argv[1], 2)
states = 0
while True:  # runs until killed
    headings = record.headings()
    for t in range(record.steps + 1):
        log.log_state(record, t, headings[t])
        states += 1
        print(states, flush=True)
        time.sleep(0.005)
    log.end_episode(record)
"""


def test_killed_writer_leaves_a_readable_file(tmp_path):
    path = tmp_path / "killed.mcap"
    proc = subprocess.Popen([sys.executable, "-c", WRITER.format(root=str(ROOT)), str(path)],
                            stdout=subprocess.PIPE, text=True, cwd=ROOT, env=os.environ.copy())
    try:
        flushed = 0
        while flushed < 25:
            line = proc.stdout.readline()
            assert line, "the writer died on its own"
            flushed = int(line)
    finally:
        proc.send_signal(signal.SIGKILL)
        proc.wait()
    assert proc.returncode == -signal.SIGKILL
    with open(path, "rb") as f:
        reader = make_reader(io.BufferedReader(_Pipe(f)))  # the non-seeking stream reader
        got = []
        try:
            for _, channel, message in reader.iter_messages(log_time_order=False):
                got.append((channel.topic, message.log_time))
        except Exception as exc:  # the truncated tail ends the stream; complete chunks came before it
            assert type(exc).__name__ in ("EndOfFile", "RecordLengthLimitExceeded", "InvalidMagic"), exc
    metrics = [t for topic, t in got if topic == "/metrics"]
    assert len(metrics) >= 25, "every state flushed before the kill is readable"
    assert metrics == sorted(metrics)
    assert len(list(read_mcap_messages(path))) == len(got)
    assert np.all(np.diff(metrics) >= 0)
