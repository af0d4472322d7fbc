"""Independent drivability and footprint checks (finite differences, shapely)."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from shapely import affinity
from shapely.geometry import box

from ohmdrive.planning import Ego, Obstacle, Path, Road
from ohmdrive.planning.bounds import DriveBounds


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
    bounds: DriveBounds, station_step: float = 1.0, *, oriented: bool = True,
) -> bool:
    """Exhaustive search over the homotopies (each obstacle that constrains a station passed
    on the left or the right) for a piecewise-jerk path: an LP
    feasibility problem per homotopy, solved by HiGHS (scipy ``linprog``), on the QP's knots
    (``qp.knots``: the network's stations, ``station_step`` apart, up to 256 of them).

    The planner's model (``ohmdrive.planning.qp``: its bounds, from ``qp_model``, and pads),
    with the corridor and the enumeration built here: ``|l'| <= slope``, ``|l''| <= curvature``,
    ``|l''_{i+1} - l''_i| <= d jerk``; the centre inside the road less ``W/2`` and the edge
    pad; per obstacle on its side, at the stations where it overlaps the rotated footprint's
    longitudinal reach ``hypot(L, W)/2`` (plus its half-length and the margin) between the
    station's neighbours, both ``l -+ (L/2) l'`` beyond its edge by the margin, ``W/2`` and the
    footprint pad (the oriented rectangle's lateral reach is ``<= W/2 + (L/2)|l'|``); the
    solver pad inside every bound; no monotonicity. ``oriented=False``: the footprint at
    heading 0 (``W/2``, the relaxation the planner may not use), for comparison.
    """
    import itertools

    import scipy.sparse as sp
    from scipy.optimize import linprog

    from ohmdrive.planning.qp import TOLERANCE_PAD, knots, qp_model

    x = knots(road.length, station_step)
    n = x.size
    d = float(x[1] - x[0])
    m = qp_model(bounds, ego, d)
    half_w, half_l = 0.5 * ego.width, (0.5 * ego.length if oriented else 0.0)
    relevant = []
    for o in obstacles:
        # ego centre x where the obstacle (moving at vx, met at t = x / v) overlaps the
        # footprint's reach: |x - (o.x + o.vx x / v)| <= half
        half = 0.5 * o.length + ego.margin + 0.5 * float(np.hypot(ego.length, ego.width))
        rel = x * (1.0 - o.vx / ego.speed) - o.x
        # linear in x: [x_{i-1}, x_{i+1}] maps onto [min, max] of its ends' values
        prev, nxt = np.r_[rel[0], rel[:-1]], np.r_[rel[1:], rel[-1]]
        near = (np.minimum(prev, nxt) <= half) & (np.maximum(prev, nxt) >= -half)
        if near.any():
            relevant.append((o, near))
    eye = sp.identity(n, format="csr")
    diff = sp.diags([-np.ones(n - 1), np.ones(n - 1)], [0, 1], shape=(n - 1, n))
    first = sp.diags([np.ones(n - 1)], [0], shape=(n - 1, n))
    second = sp.diags([np.ones(n - 1)], [1], shape=(n - 1, n))
    z = sp.csr_matrix((n - 1, n))
    zn = sp.csr_matrix((n, n))
    a_eq = sp.vstack([sp.hstack([z, diff, -0.5 * d * (first + second)]),
                      sp.hstack([diff, -d * first, -(d * d / 3.0) * first
                                 - (d * d / 6.0) * second])])
    minus, plus = sp.hstack([eye, -half_l * eye, zn]), sp.hstack([eye, half_l * eye, zn])
    jerk = sp.vstack([sp.hstack([z, z, diff]), sp.hstack([z, z, -diff])])
    centre = road.lane_center(target_lane)
    band = 0.5 * (road.lane_width - ego.width) - TOLERANCE_PAD
    pad = TOLERANCE_PAD
    for sides in itertools.product((-1, 1), repeat=len(relevant)):
        lo = np.full(n, half_w + m.edge_pad + pad)
        hi = np.full(n, road.width - half_w - m.edge_pad - pad)
        c_lo = np.full(n, -np.inf)
        c_hi = np.full(n, np.inf)
        for (o, near), side in zip(relevant, sides, strict=True):
            reach = 0.5 * o.width + ego.margin + half_w + m.footprint_pad + pad
            if side > 0:
                c_lo[near] = np.maximum(c_lo[near], o.y + reach)
            else:
                c_hi[near] = np.minimum(c_hi[near], o.y - reach)
        lo[0] = hi[0] = start_y
        lo[-1], hi[-1] = max(lo[-1], centre - band), min(hi[-1], centre + band)
        if np.any(lo > hi) or np.any(c_lo > c_hi):
            continue
        # A_ub z <= b_ub: the jerk steps, and -+ the oriented rows where bounded
        rows = [jerk]
        rhs = [np.full(2 * (n - 1), d * m.jerk)]
        for row in (minus, plus):
            upper, lower = np.isfinite(c_hi), np.isfinite(c_lo)
            rows += [row[np.flatnonzero(upper)], -row[np.flatnonzero(lower)]]
            rhs += [c_hi[upper], -c_lo[lower]]
        bounds_ = ([(a, b) for a, b in zip(lo, hi, strict=True)]
                   + [(0.0, 0.0)] + [(-m.slope, m.slope)] * (n - 2) + [(0.0, 0.0)]
                   + [(0.0, 0.0)] + [(-m.curvature, m.curvature)] * (n - 2) + [(0.0, 0.0)])
        res = linprog(np.zeros(3 * n), A_ub=sp.vstack(rows).tocsr(), b_ub=np.concatenate(rhs),
                      A_eq=a_eq, b_eq=np.zeros(2 * (n - 1)), bounds=bounds_, method="highs")
        if res.status == 0:
            return True
    return False
