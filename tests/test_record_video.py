"""H.264 writer: codec, size, frame count, faststart, atomic rename and clean failure."""

from __future__ import annotations

import os

import numpy as np
import pytest

from mjswarm.record.video import VideoError, VideoWriter, probe_video


def _frames(n: int, h: int = 64, w: int = 96):
    for i in range(n):
        frame = np.zeros((h, w, 3), np.uint8)
        frame[:, : (i * 7) % w] = (200, 40, 40)
        yield frame


def test_writes_browser_playable_h264(tmp_path):
    out = tmp_path / "clip.mp4"
    with VideoWriter(out, fps=10) as video:
        for frame in _frames(12):
            video.write(frame)
    info = probe_video(out)
    assert (info.codec, info.width, info.height, info.frames, info.pix_fmt) == ("h264", 96, 64, 12, "yuv420p")
    head = out.read_bytes()[:4096]
    assert b"moov" in head, "+faststart puts the index before the media data"
    assert os.listdir(tmp_path) == ["clip.mp4"], "no temporary file is left"
    assert out.stat().st_mode & 0o044, "the file is readable by others like any written file"


def test_failure_leaves_no_file(tmp_path):
    out = tmp_path / "broken.mp4"
    with pytest.raises(KeyError):
        with VideoWriter(out) as video:
            for frame in _frames(3):
                video.write(frame)
            raise KeyError("renderer died")
    assert os.listdir(tmp_path) == []


def test_bad_input(tmp_path):
    with pytest.raises(VideoError, match="no frames"):
        VideoWriter(tmp_path / "empty.mp4").close()
    with pytest.raises(ValueError, match="even"):
        with VideoWriter(tmp_path / "odd.mp4") as video:
            video.write(np.zeros((63, 96, 3), np.uint8))
    assert os.listdir(tmp_path) == []
    blocker = tmp_path / "file"
    blocker.write_text("x")
    with pytest.raises(VideoError, match="cannot create the folder"):
        VideoWriter(blocker / "sub" / "a.mp4")
    with pytest.raises(VideoError, match="directory"):
        VideoWriter(tmp_path)


def test_unwritable_folder(tmp_path):
    if os.geteuid() == 0:
        pytest.skip("root can write anywhere")
    locked = tmp_path / "locked"
    locked.mkdir(mode=0o500)
    with pytest.raises(VideoError, match="not writable"):
        VideoWriter(locked / "a.mp4")
