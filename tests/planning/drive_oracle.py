"""Independent drivability and footprint checks (finite differences, shapely)."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from shapely import affinity
from shapely.geometry import box

from ohmdrive.planning import Ego, Obstacle, Path


def dense(path: Path, step: float = 0.02) -> tuple[np.ndarray, np.ndarray]:
    """Positions of the path every ``step`` m (only ``y`` is taken from the path)."""
    x = np.append(np.arange(path.x[0], path.x[-1], step), path.x[-1])
    return x, path.evaluate(x)[0]


def peak_accel_and_jerk(path: Path, speed: float) -> tuple[float, float]:
    """Peak ``v^2 |kappa|`` and ``v^3 |dkappa/ds|`` from finite differences of the positions."""
    x, y = dense(path)
    dy = np.gradient(y, x)
    d2y = np.gradient(dy, x)
    kappa = d2y / (1.0 + dy * dy) ** 1.5
    s = np.concatenate(([0.0], np.cumsum(np.hypot(np.diff(x), np.diff(y)))))
    rate = np.gradient(kappa, s)
    return float(np.abs(kappa).max() * speed**2), float(np.abs(rate).max() * speed**3)


def footprint_distances(
    path: Path, obstacles: Sequence[Obstacle], ego: Ego, step: float = 0.1
) -> list[float]:
    """Smallest shapely distance between the ego rectangle, rotated by the heading of the
    positions, and each obstacle where it is when the ego passes (no margin)."""
    x, y = dense(path, step)
    psi = np.arctan(np.gradient(y, x))
    out = [np.inf] * len(obstacles)
    for xk, yk, pk in zip(x, y, psi, strict=True):
        ego_poly = affinity.rotate(
            box(xk - ego.length / 2, yk - ego.width / 2, xk + ego.length / 2, yk + ego.width / 2),
            float(pk), origin=(float(xk), float(yk)), use_radians=True)
        for i, o in enumerate(obstacles):
            cx = o.x + o.vx * xk / ego.speed
            obs = box(cx - o.length / 2, o.y - o.width / 2, cx + o.length / 2, o.y + o.width / 2)
            out[i] = min(out[i], float(ego_poly.distance(obs)) if not ego_poly.intersects(obs)
                         else -1.0)
    return out


def lane_sequence(path: Path, lane_width: float, lanes: int) -> list[int]:
    """Lanes the ego centre is in along the dense positions, repeats collapsed."""
    _, y = dense(path, 0.1)
    lane = np.clip(np.floor(y / lane_width), 0, lanes - 1).astype(int)
    keep = np.r_[True, np.diff(lane) != 0]
    return [int(v) for v in lane[keep]]
