"""Overlays: fading rover trails and LIDAR beams as 3-D scene geoms, and a text banner drawn with OpenCV."""

from __future__ import annotations

import cv2
import mujoco
import numpy as np

# Widths in pixels at 480 px (GL lines: capsules cost ~2 ms each on llvmpipe, lines almost nothing).
TRAIL_WIDTH = 3.0
BEAM_WIDTH = 1.5
CHANNEL_RGBA = np.array([
    (0.12, 0.47, 0.71, 0.95),  # agents: blue
    (0.10, 0.70, 0.20, 0.95),  # targets: green
    (0.84, 0.15, 0.16, 0.95),  # obstacles: red
])
MISS_RGBA = np.array((0.9, 0.9, 0.9, 0.35))
_IDENTITY = np.eye(3).ravel()


def _add_segment(scene: mujoco.MjvScene, a: np.ndarray, b: np.ndarray, width: float, rgba: np.ndarray) -> bool:
    """Append a line from ``a`` to ``b`` (``width`` in pixels) to ``scene``; False when the scene is full."""
    if scene.ngeom >= scene.maxgeom:
        return False
    geom = scene.geoms[scene.ngeom]
    mujoco.mjv_initGeom(geom, mujoco.mjtGeom.mjGEOM_LINE, np.zeros(3), np.zeros(3), _IDENTITY, rgba.astype(np.float32))
    mujoco.mjv_connector(geom, mujoco.mjtGeom.mjGEOM_LINE, width, a, b)
    geom.category = mujoco.mjtCatBit.mjCAT_DECOR
    scene.ngeom += 1
    return True


def add_trails(scene: mujoco.MjvScene, path: np.ndarray, colours: np.ndarray, length: int, z: float = 0.05,
               scale: float = 1.0) -> None:
    """Trails of the last ``length`` moves of each rover; ``path`` is [t+1, N, 2], older segments fade out.

    ``scale`` multiplies the line widths (frame size / 480).
    """
    if length <= 0 or len(path) < 2:
        return
    tail = path[-(length + 1):]
    k = len(tail) - 1
    step = np.abs(np.diff(tail, axis=0)).max(axis=2)  # [k, N]; vectorised: per-segment numpy calls cost ms
    for s in range(k):
        fade = 1.0 - (k - 1 - s) / length  # 1 for the newest segment
        for i in np.flatnonzero(step[s] > 1e-9):
            a, b = tail[s, i], tail[s + 1, i]
            rgba = colours[i].copy()
            rgba[3] = 0.15 + 0.8 * fade
            if not _add_segment(scene, np.array([a[0], a[1], z]), np.array([b[0], b[1], z]), TRAIL_WIDTH * scale, rgba):
                return


def add_beams(scene: mujoco.MjvScene, origin: np.ndarray, hits: np.ndarray, max_range: float, z: float,
              scale: float = 1.0) -> None:
    """One rover's LIDAR: per beam a segment to each channel's hit (colour by channel), grey when nothing is hit.

    ``hits`` is [3, B] distances in metres (``max_range`` = nothing in range).
    """
    beams = hits.shape[1]
    angles = 2 * np.pi * np.arange(beams) / beams
    dirs = np.stack([np.cos(angles), np.sin(angles)], axis=1)
    start = np.array([origin[0], origin[1], z])
    hit = hits < max_range * (1 - 1e-6)
    for k in range(beams):
        if not hit[:, k].any():
            end = start + np.array([*(dirs[k] * max_range), 0.0])
            _add_segment(scene, start, end, BEAM_WIDTH * 0.6 * scale, MISS_RGBA)
            continue
        for ch in np.flatnonzero(hit[:, k]):
            end = start + np.array([*(dirs[k] * hits[ch, k]), 0.02 * ch])  # small lift: channels stay visible
            _add_segment(scene, start, end, BEAM_WIDTH * scale, CHANNEL_RGBA[ch])


def draw_banner(frame: np.ndarray, lines: list[str]) -> np.ndarray:
    """Write ``lines`` top-left on a translucent dark box; ``frame`` is HxWx3 RGB uint8 (modified in place)."""
    h = frame.shape[0]
    scale = max(0.4, h / 900)
    thick = max(1, round(h / 480))
    pad = round(8 * scale)
    sizes = [cv2.getTextSize(s, cv2.FONT_HERSHEY_SIMPLEX, scale, thick)[0] for s in lines]
    line_h = max(s[1] for s in sizes) + pad
    box_w = max(s[0] for s in sizes) + 2 * pad
    box_h = line_h * len(lines) + pad
    roi = frame[:box_h, :box_w]
    roi[:] = (roi * 0.45).astype(np.uint8)
    for j, text in enumerate(lines):
        y = pad + line_h * (j + 1) - pad // 2
        cv2.putText(frame, text, (pad, y), cv2.FONT_HERSHEY_SIMPLEX, scale, (255, 255, 255), thick, cv2.LINE_AA)
    return frame
