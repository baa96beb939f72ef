"""Analytic 2-D LIDAR: ray-disc, ray-rectangle and ray-wall casting over batched scenes.

The casts are loops compiled with numba (one pass over each rover's scene, no temporaries): the LIDAR was
most of a kinematic step as NumPy array programs over every (rover, object) pair.

Channels are [agents | targets | obstacles]; each reports its own nearest hit, normalised by
the range (1.0 = nothing in range). A ray that starts inside a disc reports the exit point,
as MuJoCo's ray casting does (the smallest non-negative root).
"""

from __future__ import annotations

import functools

import numba
import numpy as np

from mjswarm.arrays import namespace

CHANNELS = ("agents", "targets", "obstacles")


@functools.cache
def beam_directions(num_beams: int) -> np.ndarray:
    """[B, 2] unit vectors: beam 0 along +x, counter-clockwise (read-only, made once per beam count)."""
    a = 2 * np.pi * np.arange(num_beams) / num_beams
    dirs = np.stack([np.cos(a), np.sin(a)], axis=-1)
    dirs.flags.writeable = False
    return dirs


def _disc_reach(radius: float, max_range: float, num_beams: int) -> tuple[float, float]:
    """(reach2, far_d2): discs centred further than sqrt(reach2) are out of range; beyond sqrt(far_d2) a disc
    spans fewer than FAR_WINDOW + 0.5 beams each side of its nearest beam, so only those are cast against."""
    step = 2 * np.pi / num_beams
    reach2 = (max_range + radius) ** 2
    if (FAR_WINDOW + 0.5) * step < np.pi / 2:
        return reach2, (radius / np.sin((FAR_WINDOW + 0.5) * step)) ** 2
    return reach2, np.inf


FAR_WINDOW = 2
"""Beams each side of the nearest one a far disc is cast against."""


@numba.njit(cache=True, inline="always")
def _cast_disc(ox, oy, cx, cy, r2, reach2, far_d2, dirs, step, out_row):
    """out_row[b] = min(out_row[b], hit of beam b on the disc at (cx, cy) of squared radius r2)."""
    rx = cx - ox
    ry = cy - oy
    d2 = rx * rx + ry * ry
    if not d2 < reach2:
        return
    b = dirs.shape[0]
    c = d2 - r2
    if d2 >= far_d2:
        first = np.int64(np.rint(np.arctan2(ry, rx) / step)) - FAR_WINDOW
        count = 2 * FAR_WINDOW + 1
    else:
        first, count = 0, b
    for w in range(count):
        k = (first + w) % b
        proj = rx * dirs[k, 0] + ry * dirs[k, 1]
        disc = proj * proj - c
        if disc < 0:
            continue
        root = np.sqrt(disc)
        t = proj - root
        if t < 0:
            t = proj + root  # from inside a disc: its exit point
        if t >= 0 and t < out_row[k]:
            out_row[k] = t


@numba.njit(cache=True, inline="always")
def _cast_rect(ox, oy, x0, y0, x1, y1, range2, inv, out_row):
    """out_row[b] = min(out_row[b], slab-method hit of beam b on the rectangle [x0, x1] x [y0, y1])."""
    gx = max(max(x0 - ox, 0.0), ox - x1)
    gy = max(max(y0 - oy, 0.0), oy - y1)
    if not gx * gx + gy * gy < range2:
        return
    for k in range(inv.shape[0]):
        lx = (x0 - ox) * inv[k, 0]
        hx = (x1 - ox) * inv[k, 0]
        ly = (y0 - oy) * inv[k, 1]
        hy = (y1 - oy) * inv[k, 1]
        t_near = max(max(min(lx, hx), min(ly, hy)), 0.0)
        t_far = min(max(lx, hx), max(ly, hy))
        if t_far >= t_near and t_near < out_row[k]:
            out_row[k] = t_near


@numba.njit(cache=True)
def _ray_discs(origins, dirs, centres, valid, r2, reach2, far_d2, out):
    step = 2 * np.pi / dirs.shape[0]
    for m in range(origins.shape[0]):
        for d in range(centres.shape[1]):
            if valid[m, d]:
                _cast_disc(origins[m, 0], origins[m, 1], centres[m, d, 0], centres[m, d, 1], r2, reach2, far_d2,
                           dirs, step, out[m])


@numba.njit(cache=True)
def _ray_rects(origins, rects, valid, range2, inv, out):
    for m in range(origins.shape[0]):
        for k in range(rects.shape[1]):
            if valid[m, k]:
                _cast_rect(origins[m, 0], origins[m, 1], rects[m, k, 0], rects[m, k, 1], rects[m, k, 2],
                           rects[m, k, 3], range2, inv, out[m])


@numba.njit(cache=True)
def _scan(positions, targets, alive, obstacles, obstacles_valid, dirs, inv, rover_r2, rover_reach2, rover_far2,
          target_r2, target_reach2, target_far2, range2, out):
    """out [E, N, 3, B] (filled with inf): every rover's nearest hit per channel and beam in its own scene."""
    step = 2 * np.pi / dirs.shape[0]
    for e in range(positions.shape[0]):
        for i in range(positions.shape[1]):
            ox = positions[e, i, 0]
            oy = positions[e, i, 1]
            for j in range(positions.shape[1]):
                if j != i:
                    _cast_disc(ox, oy, positions[e, j, 0], positions[e, j, 1], rover_r2, rover_reach2, rover_far2,
                               dirs, step, out[e, i, 0])
            for t in range(targets.shape[1]):
                if alive[e, t]:
                    _cast_disc(ox, oy, targets[e, t, 0], targets[e, t, 1], target_r2, target_reach2, target_far2,
                               dirs, step, out[e, i, 1])
            for k in range(obstacles.shape[1]):
                if obstacles_valid[e, k]:
                    _cast_rect(ox, oy, obstacles[e, k, 0], obstacles[e, k, 1], obstacles[e, k, 2],
                               obstacles[e, k, 3], range2, inv, out[e, i, 2])


@functools.cache
def _inverse_beams(num_beams: int) -> np.ndarray:
    return _inverse_dirs(beam_directions(num_beams))


def _inverse_dirs(dirs: np.ndarray) -> np.ndarray:
    # A zero direction component becomes a tiny one: the slab test stays finite (no 0 * inf).
    return 1.0 / np.where(np.abs(dirs) < 1e-12, 1e-12, dirs)


def ray_discs(
    origins: np.ndarray, dirs: np.ndarray, centres: np.ndarray, radius: float, valid: np.ndarray, max_range: float
) -> np.ndarray:
    """Nearest hit distance per origin and beam over a set of discs.

    origins [M, 2]; dirs [B, 2] evenly spaced from +x counter-clockwise; centres [M, D, 2]
    (each origin its own candidate set); valid [M, D]. Returns [M, B], ``inf`` where no disc
    is hit. Only discs within reach are cast against, and a far disc only against the few
    beams its angular width can touch, so the cost follows the objects near each rover.
    """
    out = np.full((origins.shape[0], dirs.shape[0]), np.inf)
    reach2, far_d2 = _disc_reach(radius, max_range, dirs.shape[0])
    _ray_discs(np.ascontiguousarray(origins, dtype=np.float64), np.ascontiguousarray(dirs, dtype=np.float64),
               np.ascontiguousarray(centres, dtype=np.float64), np.ascontiguousarray(valid, dtype=np.bool_),
               radius * radius, reach2, far_d2, out)
    return out


def ray_rects(
    origins: np.ndarray, dirs: np.ndarray, rects: np.ndarray, valid: np.ndarray, max_range: float
) -> np.ndarray:
    """Nearest hit per origin and beam over axis-aligned rectangles (slab method).

    origins [M, 2]; rects [M, K, 4] (xmin, ymin, xmax, ymax); valid [M, K]. Returns [M, B],
    ``inf`` where nothing is hit. Only rectangles within range of the origin are cast against.
    """
    out = np.full((origins.shape[0], dirs.shape[0]), np.inf)
    _ray_rects(np.ascontiguousarray(origins, dtype=np.float64), np.ascontiguousarray(rects, dtype=np.float64),
               np.ascontiguousarray(valid, dtype=np.bool_), max_range * max_range, _inverse_dirs(dirs), out)
    return out


def ray_walls(origins: np.ndarray, dirs: np.ndarray, map_size: tuple[float, float]) -> np.ndarray:
    """Distance along each beam to the map boundary, seen from inside: [M, B]."""
    inv = _inverse_dirs(dirs)  # [B, 2]
    t = np.full((origins.shape[0], dirs.shape[0]), np.inf)
    for axis, size in enumerate(map_size):
        o = origins[:, axis, None]
        # The exit face is the far one along the beam: max of the two slab distances.
        np.minimum(t, np.maximum(-o * inv[None, :, axis], (size - o) * inv[None, :, axis]), out=t)
    return np.maximum(t, 0.0)


def encode_lidar(distances: np.ndarray, max_range: float, occlusion: bool) -> np.ndarray:
    """[..., 3, B] hit distances -> [..., 3 * B] float32 readings in [0, 1] (1.0 = nothing).

    With occlusion a beam stops at its first hit of any class: the other channels read 1.0. NumPy arrays or any
    array API library's (``mjswarm.arrays``).
    """
    xp = namespace(distances)
    d = xp.clip(distances, max=max_range)
    if occlusion:
        first = xp.min(d, axis=-2, keepdims=True)
        d = xp.where(d <= first, d, max_range)
    out = xp.astype(d / max_range, xp.float32)
    return xp.reshape(out, (*out.shape[:-2], -1))


def lidar_scan(
    positions: np.ndarray,
    targets: np.ndarray,
    targets_alive: np.ndarray,
    obstacles: np.ndarray,
    obstacles_valid: np.ndarray,
    map_size: tuple[float, float],
    rover_radius: float,
    target_radius: float,
    num_beams: int,
    max_range: float,
) -> np.ndarray:
    """Per-channel hit distances [E, N, 3, B] for every rover of every environment.

    positions [E, N, 2]; targets [E, T, 2] with alive [E, T]; obstacles [E, K, 4] with
    valid [E, K]. Each rover's own disc is excluded from the agents channel.
    """
    e, n, _ = positions.shape
    dirs = beam_directions(num_beams)
    out = np.full((e, n, 3, num_beams), np.inf)
    rover_reach2, rover_far2 = _disc_reach(rover_radius, max_range, num_beams)
    target_reach2, target_far2 = _disc_reach(target_radius, max_range, num_beams)
    _scan(np.ascontiguousarray(positions, dtype=np.float64), np.ascontiguousarray(targets, dtype=np.float64),
          np.ascontiguousarray(targets_alive, dtype=np.bool_), np.ascontiguousarray(obstacles, dtype=np.float64),
          np.ascontiguousarray(obstacles_valid, dtype=np.bool_), dirs, _inverse_beams(num_beams),
          rover_radius * rover_radius, rover_reach2, rover_far2, target_radius * target_radius, target_reach2,
          target_far2, max_range * max_range, out)
    walls = ray_walls(positions.reshape(e * n, 2), dirs, map_size).reshape(e, n, num_beams)
    np.minimum(out[:, :, 2], walls, out=out[:, :, 2])
    return out
