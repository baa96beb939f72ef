"""Colours and sizes shared by the videos and the MCAP log (no mujoco import here)."""

from __future__ import annotations

import numpy as np

ROVER_HEIGHT = 0.6
"""Height of the rover discs in the MCAP log (m)."""
TARGET_RGBA = (0.15, 0.75, 0.25, 1.0)
ROCK_RGBA = (0.45, 0.42, 0.40, 1.0)
WALL_RGBA = (0.35, 0.33, 0.32, 1.0)


def rover_colours(n: int) -> np.ndarray:
    """[n, 4] RGBA: matplotlib's tab10 cycle, so videos match the figures."""
    tab10 = np.array([
        (31, 119, 180), (255, 127, 14), (44, 160, 44), (214, 39, 40), (148, 103, 189),
        (140, 86, 75), (227, 119, 194), (127, 127, 127), (188, 189, 34), (23, 190, 207),
    ]) / 255.0
    rgb = tab10[np.arange(n) % 10]
    return np.concatenate([rgb, np.ones((n, 1))], axis=1)
