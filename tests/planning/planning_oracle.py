"""Independent reference implementations for the planner tests (shapely + networkx)."""

from __future__ import annotations

import math
from collections.abc import Sequence

import networkx as nx
import numpy as np
from shapely.geometry import MultiPolygon, Polygon, box

from ohmdrive.planning import Ego, Obstacle, PlannerConfig, Road


def _ego_box(u: float, y: float, ego: Ego) -> Polygon:
    hl = 0.5 * ego.length + ego.margin
    hw = 0.5 * ego.width + ego.margin
    return box(u - hl, y - hw, u + hl, y + hw)


def swept_hits(
    xa: float, ya: float, xb: float, yb: float, obstacle: Obstacle, ego: Ego, shrink: float = 0.0
) -> bool:
    """Does the ego footprint (with margin) swept from (xa, ya) to (xb, yb) hit the obstacle?

    Worked in the obstacle's rest frame: the ego is at ``u = x - (x0 + vx x / speed)``.
    """
    rate = 1.0 - obstacle.vx / ego.speed
    ua, ub = xa * rate - obstacle.x, xb * rate - obstacle.x
    swept = MultiPolygon([_ego_box(ua, ya, ego), _ego_box(ub, yb, ego)]).convex_hull
    hl, hw = 0.5 * obstacle.length - shrink, 0.5 * obstacle.width - shrink
    return bool(swept.intersects(box(-hl, obstacle.y - hw, hl, obstacle.y + hw)))


def polyline_clear(
    x: np.ndarray, y: np.ndarray, obstacles: Sequence[Obstacle], ego: Ego, shrink: float = 1e-7
) -> bool:
    """True iff the swept footprint along the polyline hits no obstacle."""
    for k in range(len(x) - 1):
        for o in obstacles:
            if swept_hits(x[k], y[k], x[k + 1], y[k + 1], o, ego, shrink):
                return False
    return True


def lattice(road: Road, config: PlannerConfig, ego: Ego) -> tuple[list[float], list[float]]:
    """Stations and offsets as documented in docs/planner.md."""
    n = max(1, math.ceil(road.length / config.station_step - 1e-9))
    stations = [road.length * k / n for k in range(n + 1)]
    dy = config.lateral_step
    lo, hi = 0.5 * ego.width, road.width - 0.5 * ego.width
    offsets = [j * dy for j in range(int(road.width / dy) + 2) if lo - 1e-9 <= j * dy <= hi + 1e-9]
    return stations, offsets


def goal_offsets(road: Road, config: PlannerConfig, ego: Ego, offsets: list[float]) -> set[int]:
    c = road.lane_center(config.target_lane)
    half = 0.5 * (road.lane_width - ego.width)
    goal = {j for j, y in enumerate(offsets) if abs(y - c) <= half + 1e-9}
    goal.add(min(range(len(offsets)), key=lambda j: abs(offsets[j] - c)))
    return goal


def exhaustive_path_exists(
    road: Road, obstacles: Sequence[Obstacle], config: PlannerConfig, ego: Ego
) -> bool:
    """Breadth-first search over the collision-free lattice (shapely geometry, networkx)."""
    stations, offsets = lattice(road, config, ego)
    start = min(range(len(offsets)), key=lambda j: abs(offsets[j] - config.start_y))
    g = nx.DiGraph()
    g.add_node((0, start))
    for k in range(len(stations) - 1):
        for j in range(len(offsets)):
            for d in (-1, 0, 1):
                j1 = j + d
                if not 0 <= j1 < len(offsets):
                    continue
                xa, ya, xb, yb = stations[k], offsets[j], stations[k + 1], offsets[j1]
                if not any(swept_hits(xa, ya, xb, yb, o, ego) for o in obstacles):
                    g.add_edge((k, j), (k + 1, j1))
    last = len(stations) - 1
    for j in goal_offsets(road, config, ego, offsets):
        g.add_edge((last, j), "sink")
    return "sink" in g and nx.has_path(g, (0, start), "sink")


def dijkstra_resistance(plan: object) -> float:
    """Minimum path resistance on the plan's pruned network (networkx Dijkstra)."""
    g = nx.DiGraph()
    n_off = plan.offsets.size  # type: ignore[attr-defined]
    a = plan.edge_from.astype(int)  # type: ignore[attr-defined]
    b = a + n_off + plan.edge_dir.astype(int)  # type: ignore[attr-defined]
    for u, v, r in zip(a, b, plan.edge_resistance, strict=True):  # type: ignore[attr-defined]
        g.add_edge(int(u), int(v), weight=float(r))
    for node in plan.goal:  # type: ignore[attr-defined]
        if int(node) in g:
            g.add_edge(int(node), "sink", weight=0.0)
    start = int(np.argmin(np.abs(plan.offsets - plan.y[0])))  # type: ignore[attr-defined]
    return float(nx.dijkstra_path_length(g, start, "sink"))
