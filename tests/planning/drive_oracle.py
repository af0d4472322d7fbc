"""Independent drivability and footprint checks (finite differences, shapely)."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from shapely import affinity
from shapely.geometry import box

from ohmdrive.planning import Ego, Obstacle, Path, Road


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


def drivable_path_exists(
    road: Road, obstacles: Sequence[Obstacle], target_lane: int, start_y: float, ego: Ego,
    max_curvature: float, max_curvature_rate: float, step: float = 1.0,
) -> bool:
    """Exhaustive search over the homotopies (each obstacle that meets the road passed on the
    left or the right) for a piecewise-jerk path on stations ``step`` apart: an LP
    feasibility problem per homotopy, solved by HiGHS (scipy ``linprog``).

    A relaxation of the planner's problem: the footprint at heading 0 (the oriented one only
    reaches further), ``|y''| <= max_curvature``, ``|y''_{i+1} - y''_i| <= step
    max_curvature_rate``, no monotonicity; stations constrained where the obstacle overlaps
    the ego within one station. No drivable path exists (in this model) if it finds none.
    """
    import itertools

    import scipy.sparse as sp
    from scipy.optimize import linprog

    n = round(road.length / step) + 1
    x = np.linspace(0.0, road.length, n)
    d = float(x[1] - x[0])
    half_w = 0.5 * ego.width
    relevant = []
    for o in obstacles:
        rate = 1.0 - o.vx / ego.speed
        half = 0.5 * o.length + 0.5 * ego.length + ego.margin
        if abs(rate) < 1e-12:
            near = np.full(n, abs(o.x) <= half)
        else:
            a, b = sorted(((o.x - half) / rate, (o.x + half) / rate))
            near = (a <= np.r_[x[1:], x[-1]]) & (b >= np.r_[x[0], x[:-1]])
        if near.any():
            relevant.append((o, near))
    diff = sp.diags([-np.ones(n - 1), np.ones(n - 1)], [0, 1], shape=(n - 1, n))
    first = sp.diags([np.ones(n - 1)], [0], shape=(n - 1, n))
    second = sp.diags([np.ones(n - 1)], [1], shape=(n - 1, n))
    z = sp.csr_matrix((n - 1, n))
    a_eq = sp.vstack([sp.hstack([z, diff, -0.5 * d * (first + second)]),
                      sp.hstack([diff, -d * first, -(d * d / 3.0) * first
                                 - (d * d / 6.0) * second])])
    a_ub = sp.vstack([sp.hstack([z, z, diff]), sp.hstack([z, z, -diff])])
    b_ub = np.full(2 * (n - 1), d * max_curvature_rate)
    centre = road.lane_center(target_lane)
    band = 0.5 * (road.lane_width - ego.width)
    for sides in itertools.product((-1, 1), repeat=len(relevant)):
        lo = np.full(n, half_w)
        hi = np.full(n, road.width - half_w)
        for (o, near), side in zip(relevant, sides, strict=True):
            reach = 0.5 * o.width + half_w + ego.margin
            if side > 0:
                lo[near] = np.maximum(lo[near], o.y + reach)
            else:
                hi[near] = np.minimum(hi[near], o.y - reach)
        lo[0] = hi[0] = start_y
        lo[-1], hi[-1] = max(lo[-1], centre - band), min(hi[-1], centre + band)
        if np.any(lo > hi):
            continue
        bounds = ([(a, b) for a, b in zip(lo, hi, strict=True)]
                  + [(0.0, 0.0)] + [(None, None)] * (n - 2) + [(0.0, 0.0)]
                  + [(0.0, 0.0)] + [(-max_curvature, max_curvature)] * (n - 2) + [(0.0, 0.0)])
        res = linprog(np.zeros(3 * n), A_ub=a_ub, b_ub=b_ub, A_eq=a_eq,
                      b_eq=np.zeros(2 * (n - 1)), bounds=bounds, method="highs")
        if res.status == 0:
            return True
    return False
