"""Analytic 2-D LIDAR: ray-disc, ray-rectangle and ray-wall casting over batched scenes.

Channels are [agents | targets | obstacles]; each reports its own nearest hit, normalised by
the range (1.0 = nothing in range). A ray that starts inside a disc reports the exit point,
as MuJoCo's ray casting does (the smallest non-negative root).
"""

from __future__ import annotations

import numpy as np

CHANNELS = ("agents", "targets", "obstacles")


def beam_directions(num_beams: int) -> np.ndarray:
    """[B, 2] unit vectors: beam 0 along +x, counter-clockwise."""
    a = 2 * np.pi * np.arange(num_beams) / num_beams
    return np.stack([np.cos(a), np.sin(a)], axis=-1)


def ray_discs(
    origins: np.ndarray, dirs: np.ndarray, centres: np.ndarray, radius: float, valid: np.ndarray, max_range: float
) -> np.ndarray:
    """Nearest hit distance per origin and beam over a set of discs.

    origins [M, 2]; dirs [B, 2] evenly spaced from +x counter-clockwise; centres [M, D, 2]
    (each origin its own candidate set); valid [M, D]. Returns [M, B], ``inf`` where no disc
    is hit. Only discs within reach are cast against, and a far disc only against the few
    beams its angular width can touch, so the cost follows the objects near each rover.
    """
    m, b = origins.shape[0], dirs.shape[0]
    out = np.full((m, b), np.inf)
    rel = centres - origins[:, None, :]
    d2 = rel[..., 0] ** 2 + rel[..., 1] ** 2
    cand = valid & (d2 < (max_range + radius) ** 2)
    step = 2 * np.pi / b
    half = 2  # beams each side of the nearest one cast against a far disc
    if (half + 0.5) * step < np.pi / 2:
        far_d2 = (radius / np.sin((half + 0.5) * step)) ** 2  # beyond this the disc spans < (half+.5) beams
    else:
        far_d2 = np.inf
    flat = out.reshape(-1)
    for subset, window in ((cand & (d2 >= far_d2), half), (cand & (d2 < far_d2), None)):
        mi, di = np.nonzero(subset)
        if mi.size == 0:
            continue
        r = rel[mi, di]  # [P, 2]
        if window is None:
            beams = np.broadcast_to(np.arange(b), (mi.size, b))
        else:
            centre_beam = np.rint(np.arctan2(r[:, 1], r[:, 0]) / step).astype(np.int64)
            beams = (centre_beam[:, None] + np.arange(-window, window + 1)[None]) % b
        proj = r[:, 0, None] * dirs[beams, 0] + r[:, 1, None] * dirs[beams, 1]  # [P, W]
        disc = proj * proj - (d2[mi, di] - radius * radius)[:, None]
        root = np.sqrt(np.maximum(disc, 0.0))
        near = proj - root
        t = np.where(near >= 0, near, proj + root)  # from inside a disc: its exit point
        t = np.where((disc >= 0) & (t >= 0), t, np.inf)
        np.minimum.at(flat, (mi[:, None] * b + beams).ravel(), t.ravel())
    return out


def ray_rects(
    origins: np.ndarray, dirs: np.ndarray, rects: np.ndarray, valid: np.ndarray, max_range: float
) -> np.ndarray:
    """Nearest hit per origin and beam over axis-aligned rectangles (slab method).

    origins [M, 2]; rects [M, K, 4] (xmin, ymin, xmax, ymax); valid [M, K]. Returns [M, B],
    ``inf`` where nothing is hit. Only rectangles within range of the origin are cast against.
    """
    m, b = origins.shape[0], dirs.shape[0]
    out = np.full((m, b), np.inf)
    if rects.shape[1] == 0:
        return out
    ox = origins[:, None, 0]
    oy = origins[:, None, 1]
    gx = np.maximum(np.maximum(rects[..., 0] - ox, 0.0), ox - rects[..., 2])
    gy = np.maximum(np.maximum(rects[..., 1] - oy, 0.0), oy - rects[..., 3])
    mi, ki = np.nonzero(valid & (gx * gx + gy * gy < max_range * max_range))
    if mi.size == 0:
        return out
    # A zero direction component becomes a tiny one: the slab test stays finite (no 0 * inf).
    safe = np.where(np.abs(dirs) < 1e-12, 1e-12, dirs)
    inv = 1.0 / safe
    o = origins[mi][:, None, :]  # [P, 1, 2]
    r = rects[mi, ki][:, None, :]  # [P, 1, 4]
    lo = (r[..., 0:2] - o) * inv[None]  # [P, B, 2]
    hi = (r[..., 2:4] - o) * inv[None]
    near = np.minimum(lo, hi)
    far = np.maximum(lo, hi)
    t_near = np.maximum(near[..., 0], near[..., 1])
    t_far = np.minimum(far[..., 0], far[..., 1])
    t_near = np.maximum(t_near, 0.0)
    t = np.where(t_far >= t_near, t_near, np.inf)
    _segment_min(out, mi, t)
    return out


def _segment_min(out: np.ndarray, rows: np.ndarray, values: np.ndarray) -> None:
    """out[row] = min(values of that row); ``rows`` sorted ascending (as np.nonzero gives)."""
    starts = np.flatnonzero(np.r_[True, rows[1:] != rows[:-1]])
    out[rows[starts]] = np.minimum.reduceat(values, starts, axis=0)


def ray_walls(origins: np.ndarray, dirs: np.ndarray, map_size: tuple[float, float]) -> np.ndarray:
    """Distance along each beam to the map boundary, seen from inside: [M, B]."""
    inv = 1.0 / np.where(np.abs(dirs) < 1e-12, 1e-12, dirs)  # [B, 2]
    t = np.full((origins.shape[0], dirs.shape[0]), np.inf)
    for axis, size in enumerate(map_size):
        o = origins[:, axis, None]
        # The exit face is the far one along the beam: max of the two slab distances.
        np.minimum(t, np.maximum(-o * inv[None, :, axis], (size - o) * inv[None, :, axis]), out=t)
    return np.maximum(t, 0.0)


def encode_lidar(distances: np.ndarray, max_range: float, occlusion: bool) -> np.ndarray:
    """[..., 3, B] hit distances -> [..., 3 * B] float32 readings in [0, 1] (1.0 = nothing).

    With occlusion a beam stops at its first hit of any class: the other channels read 1.0.
    """
    d = np.minimum(distances, max_range)
    if occlusion:
        first = d.min(axis=-2, keepdims=True)
        d = np.where(d <= first, d, max_range)
    out = (d / max_range).astype(np.float32)
    return out.reshape(*out.shape[:-2], -1)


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
    origins = positions.reshape(e * n, 2)
    others = np.broadcast_to(positions[:, None, :, :], (e, n, n, 2)).reshape(e * n, n, 2)
    not_self = np.broadcast_to(~np.eye(n, dtype=bool)[None], (e, n, n)).reshape(e * n, n)
    agents = ray_discs(origins, dirs, others, rover_radius, not_self, max_range)
    t = targets.shape[1]
    tgt = ray_discs(
        origins,
        dirs,
        np.broadcast_to(targets[:, None], (e, n, t, 2)).reshape(e * n, t, 2),
        target_radius,
        np.broadcast_to(targets_alive[:, None], (e, n, t)).reshape(e * n, t),
        max_range,
    )
    k = obstacles.shape[1]
    rocks = ray_rects(
        origins,
        dirs,
        np.broadcast_to(obstacles[:, None], (e, n, k, 4)).reshape(e * n, k, 4),
        np.broadcast_to(obstacles_valid[:, None], (e, n, k)).reshape(e * n, k),
        max_range,
    )
    obst = np.minimum(rocks, ray_walls(origins, dirs, map_size))
    return np.stack([agents, tgt, obst], axis=1).reshape(e, n, 3, num_beams)
