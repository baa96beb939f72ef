"""H.264 mp4 files that browsers play, written atomically, and a probe to check them.

OpenCV's bundled FFmpeg has no H.264 encoder, so frames go to imageio-ffmpeg's ffmpeg with
libx264, yuv420p and +faststart. Frames are written to a temporary name in the target folder and
renamed on success (``mjswarm.atomic.PartialFile``); on any failure the partial file is deleted, so a
video that exists is complete.
"""

from __future__ import annotations

import json
import os
import re
import subprocess
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from mjswarm.atomic import PartialFile


class VideoError(RuntimeError):
    """The video cannot be written (path, encoder) or read back."""


def check_writable(path: str | Path) -> Path:
    """The resolved output path; raises VideoError if its folder cannot be created or written."""
    path = Path(path)
    folder = path.parent if str(path.parent) else Path(".")
    try:
        folder.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise VideoError(f"cannot create the folder of {str(path)!r}: {exc.strerror or exc}") from exc
    if not os.access(folder, os.W_OK | os.X_OK):
        raise VideoError(f"cannot write {str(path)!r}: folder {str(folder)!r} is not writable")
    if path.is_dir():
        raise VideoError(f"cannot write {str(path)!r}: it is a directory")
    return path


class VideoWriter:
    """``with VideoWriter(path, fps) as w: w.write(frame)`` - RGB uint8 frames of one fixed even size."""

    def __init__(self, path: str | Path, fps: float = 10.0, crf: int = 23) -> None:
        self.path = check_writable(path)
        self.fps = fps
        self.crf = crf
        self.frames = 0
        self._gen = None
        self._size: tuple[int, int] | None = None
        self._file = PartialFile(self.path, ".part.mp4")

    def write(self, frame: np.ndarray) -> None:
        frame = np.ascontiguousarray(frame, dtype=np.uint8)
        if frame.ndim != 3 or frame.shape[2] != 3:
            raise ValueError(f"frames must be HxWx3 RGB, got shape {frame.shape}")
        h, w = frame.shape[:2]
        if self._gen is None:
            if h % 2 or w % 2:
                raise ValueError(f"yuv420p needs an even frame size, got {w}x{h}")
            import imageio_ffmpeg

            self._size = (w, h)
            self._gen = imageio_ffmpeg.write_frames(
                str(self._file.tmp), (w, h), fps=self.fps, codec="libx264", pix_fmt_in="rgb24", pix_fmt_out="yuv420p",
                quality=None, macro_block_size=2,
                output_params=["-crf", str(self.crf), "-preset", "veryfast", "-movflags", "+faststart"],
                ffmpeg_log_level="error",
            )
            self._gen.send(None)  # start ffmpeg
        elif (w, h) != self._size:
            raise ValueError(f"frame size changed from {self._size} to {(w, h)}")
        self._gen.send(frame)
        self.frames += 1

    def close(self) -> Path:
        """Finish encoding and move the file into place."""
        if self._gen is None:
            self.abort()
            raise VideoError(f"no frames were written to {str(self.path)!r}")
        try:
            self._gen.close()
        except Exception as exc:
            self.abort()
            raise VideoError(f"ffmpeg failed while finishing {str(self.path)!r}: {exc}") from exc
        self._gen = None
        return self._file.commit()

    def abort(self) -> None:
        """Stop ffmpeg and delete the partial file."""
        if self._gen is not None:
            try:
                self._gen.close()
            except Exception:  # noqa: S110 - ffmpeg already failed or was killed; the file goes anyway
                pass
            self._gen = None
        self._file.discard()

    def __enter__(self) -> VideoWriter:
        return self

    def __exit__(self, exc_type, exc, tb) -> None:
        if exc_type is None:
            self.close()
        else:
            self.abort()


@dataclass
class VideoInfo:
    codec: str
    width: int
    height: int
    frames: int
    pix_fmt: str


def probe_video(path: str | Path) -> VideoInfo:
    """Decode ``path`` with ffmpeg: codec, size, pixel format and the number of frames actually decoded."""
    import imageio_ffmpeg

    exe = imageio_ffmpeg.get_ffmpeg_exe()
    proc = subprocess.run([exe, "-hide_banner", "-i", str(path), "-map", "0:v:0", "-f", "null", "-"],
                          capture_output=True, text=True)
    if proc.returncode != 0:
        raise VideoError(f"ffmpeg cannot decode {str(path)!r}: {proc.stderr.strip()[-400:]}")
    err = proc.stderr
    stream = re.search(r"Stream #0:\d+.*?: Video: (\w+)[^,]*, (\w+)[^,]*,.*? (\d+)x(\d+)", err)
    frames = re.findall(r"frame=\s*(\d+)", err)
    if not stream or not frames:
        raise VideoError(f"cannot parse ffmpeg's report on {str(path)!r}: {json.dumps(err[-400:])}")
    codec, pix_fmt, w, h = stream.groups()
    return VideoInfo(codec, int(w), int(h), int(frames[-1]), pix_fmt)
