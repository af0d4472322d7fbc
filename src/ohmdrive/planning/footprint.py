"""The ego's oriented footprint against the obstacles: a conservative clear test and the
exact signed clearance.

The ego is a ``length x width`` rectangle centred on the path point, rotated by the path
heading ``psi``. Its axis-aligned bounding box has half-extents
``hx(psi) = (L |cos psi| + W |sin psi|) / 2`` and ``hy(psi) = (L |sin psi| + W |cos psi|) / 2``;
``hy`` is exactly the rotated rectangle's lateral reach. The planner's test
(:func:`oriented_hits`) inflates every obstacle, per path segment, by that box at the
largest heading the segment can have, plus the margin and the most the curve can leave
the segment's chord: the footprint lies inside the box, so a segment reported clear is clear
(it can report a touch that the exact test would not, at a rotated corner). Moving obstacles
are placed where they are when the ego passes (the relative coordinate of
:mod:`ohmdrive.planning.road`). :func:`clearances` gives the exact signed distance between
the rotated rectangle and each obstacle at the samples.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
from numpy.typing import NDArray

from ohmdrive.planning.road import COLLISION_TOL, Ego, Obstacle

FloatArray = NDArray[np.float64]


def half_extents(length: float, width: float, psi: FloatArray) -> tuple[FloatArray, FloatArray]:
    """Half-extents ``(hx, hy)`` [m] of the bounding box of the rectangle rotated by ``psi``.

    Parameters
    ----------
    length
        Length of the rectangle [m].
    width
        Width of the rectangle [m].
    psi
        Heading [rad].
    """
    c, s = np.abs(np.cos(psi)), np.abs(np.sin(psi))
    return 0.5 * (length * c + width * s), 0.5 * (length * s + width * c)


def max_half_extents(length: float, width: float, psi_max: FloatArray
                 ) -> tuple[FloatArray, FloatArray]:
    """Largest half-extents over headings ``|psi| <= psi_max`` (``psi_max < pi/2``).

    ``hy`` grows with ``|psi|`` up to ``atan(L/W)``; ``hx`` up to ``atan(W/L)``.

    Parameters
    ----------
    length
        Length of the rectangle [m].
    width
        Width of the rectangle [m].
    psi_max
        Largest absolute heading [rad].
    """
    hx, _ = half_extents(length, width, np.minimum(psi_max, math.atan2(width, length)))
    _, hy = half_extents(length, width, np.minimum(psi_max, math.atan2(length, width)))
    return hx, hy


def oriented_hits(
    x: FloatArray,
    y: FloatArray,
    psi: FloatArray,
    obstacles: Sequence[Obstacle],
    ego: Ego,
    *,
    max_d2y: float,
    touched: NDArray[np.bool_] | None = None,
) -> list[int]:
    """Obstacles that the oriented ego footprint (with ``ego.margin``) may touch along a path.

    Parameters
    ----------
    x, y, psi
        Path samples [m, m, rad], ``x`` increasing.
    obstacles
        The obstacles.
    ego
        Footprint, speed and margin.
    max_d2y
        An upper bound of ``|y''|`` [1/m] along the path (bounds the heading change within a
        segment and the curve's distance from the chord).
    touched
        Optional ``(len(x) - 1,)`` output: set True at the segments that may touch.

    Returns
    -------
    list of int
        Indices of the obstacles the conservative test cannot clear (empty: clear).
    """
    if not obstacles:
        return []
    dx = np.diff(x)
    # heading within a segment: |dpsi/dx| = |y''| / (1 + y'^2) <= max_d2y
    psi_seg = np.maximum(np.abs(psi[:-1]), np.abs(psi[1:])) + dx * max_d2y
    psi_seg = np.minimum(psi_seg, 0.5 * math.pi - 1e-6)
    hx, hy = max_half_extents(ego.length, ego.width, psi_seg)
    chord = 0.125 * dx * dx * max_d2y  # |y - chord| <= dx^2 max|y''| / 8
    xa, xb, ya, yb = x[:-1], x[1:], y[:-1], y[1:]
    hits: list[int] = []
    with np.errstate(divide="ignore", invalid="ignore"):
        for i, o in enumerate(obstacles):
            rate = 1.0 - o.vx / ego.speed
            hl = 0.5 * o.length + ego.margin + hx + COLLISION_TOL
            hw = 0.5 * o.width + ego.margin + hy + chord + COLLISION_TOL
            ua = xa * rate - o.x
            ub = xb * rate - o.x
            lo, hi = _slab(ua, ub - ua, hl)
            lo2, hi2 = _slab(ya - o.y, yb - ya, hw)
            seg = np.maximum(lo, lo2) <= np.minimum(hi, hi2)
            if bool(np.any(seg)):
                hits.append(i)
                if touched is not None:
                    touched |= seg
    return hits


def _slab(p: FloatArray, dp: FloatArray, half: FloatArray) -> tuple[FloatArray, FloatArray]:
    """Parameter interval in [0, 1] where ``|p + t dp| <= half`` (empty: lo > hi)."""
    t1 = (-half - p) / dp
    t2 = (half - p) / dp
    moving = dp != 0.0
    inside = np.abs(p) <= half
    lo = np.where(moving, np.maximum(np.minimum(t1, t2), 0.0), np.where(inside, 0.0, 2.0))
    hi = np.where(moving, np.minimum(np.maximum(t1, t2), 1.0), np.where(inside, 1.0, -1.0))
    return lo, hi


def _corners(cx: FloatArray, cy: FloatArray, hl: float, hw: float, psi: FloatArray
             ) -> FloatArray:
    """Corners ``(N, 4, 2)`` of rectangles of half-sizes ``hl, hw`` centred at ``(cx, cy)``
    rotated by ``psi``, counter-clockwise."""
    c, s = np.cos(psi)[:, None], np.sin(psi)[:, None]
    lx = np.array([hl, -hl, -hl, hl])[None, :]
    ly = np.array([hw, hw, -hw, -hw])[None, :]
    return np.stack((cx[:, None] + c * lx - s * ly, cy[:, None] + s * lx + c * ly), axis=-1)


def _point_segment(p: FloatArray, a: FloatArray, b: FloatArray) -> FloatArray:
    """Distance from points ``p`` to segments ``a -> b`` (broadcast over leading axes)."""
    ab = b - a
    t = np.clip(np.sum((p - a) * ab, axis=-1) / np.sum(ab * ab, axis=-1), 0.0, 1.0)
    d = p - (a + t[..., None] * ab)
    result: FloatArray = np.hypot(d[..., 0], d[..., 1])
    return result


def _signed_distance(pa: FloatArray, pb: FloatArray) -> FloatArray:
    """Signed distance between convex quadrilaterals ``pa``, ``pb`` ``(N, 4, 2)``: the
    Euclidean distance when apart, minus the penetration depth (separating axes) when they
    overlap."""
    gap = np.full(pa.shape[0], -np.inf)
    for poly in (pa, pb):
        for e in range(2):
            edge = poly[:, e + 1] - poly[:, e]
            axis = np.stack((edge[:, 1], -edge[:, 0]), axis=-1)
            axis /= np.hypot(axis[:, 0], axis[:, 1])[:, None]
            proj_a = np.einsum("nkd,nd->nk", pa, axis)
            proj_b = np.einsum("nkd,nd->nk", pb, axis)
            sep = np.maximum(proj_b.min(axis=1) - proj_a.max(axis=1),
                             proj_a.min(axis=1) - proj_b.max(axis=1))
            gap = np.maximum(gap, sep)
    dist = np.full(pa.shape[0], np.inf)
    for p, q in ((pa, pb), (pb, pa)):
        for e in range(4):
            a, b = q[:, e], q[:, (e + 1) % 4]
            d = _point_segment(p, a[:, None, :], b[:, None, :]).min(axis=1)
            dist = np.minimum(dist, d)
    result: FloatArray = np.where(gap > 0.0, dist, gap)
    return result


def clearances(
    x: FloatArray, y: FloatArray, psi: FloatArray, obstacles: Sequence[Obstacle], ego: Ego
) -> list[tuple[float, float]]:
    """Exact signed distance [m] between the oriented ego footprint (no margin) and each
    obstacle, minimised over the path samples, and the ``x`` [m] of the minimum.

    A moving obstacle is where it is when the ego is at the sample (``t = x / speed``).
    Negative: overlap (minus the penetration depth). Compare with ``ego.margin``.

    Parameters
    ----------
    x
        Stations of the path samples [m].
    y
        Lateral positions of the samples [m].
    psi
        Headings of the samples [rad].
    obstacles
        The obstacles.
    ego
        The ego vehicle (footprint, speed, margin).
    """
    ego_c = _corners(x, y, 0.5 * ego.length, 0.5 * ego.width, psi)
    zero = np.zeros_like(x)
    out: list[tuple[float, float]] = []
    for o in obstacles:
        cx = o.x + o.vx * x / ego.speed
        obs_c = _corners(cx, zero + o.y, 0.5 * o.length, 0.5 * o.width, zero)
        d = _signed_distance(ego_c, obs_c)
        k = int(np.argmin(d))
        out.append((float(d[k]), float(x[k])))
    return out
