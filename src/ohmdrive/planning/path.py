"""A smoothed lane-change path: piecewise flat, with analytic blends for each transition."""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import cached_property
from typing import Any, Literal

import numpy as np
from numpy.typing import ArrayLike, NDArray

FloatArray = NDArray[np.float64]
Blend = Literal["paper", "g2"]
PathMethod = Literal["paper", "g2", "qp"]

#: Kinds of a packed path (:attr:`Path.packed`).
PATH_PAPER, PATH_G2, PATH_SPLINE = 0.0, 1.0, 2.0
#: The packed path of a scenario without one (flat at 0).
NO_PATH = (PATH_G2, 0.0, 0.0)
_ROW = 4  # values per packed row


def blend(method: Blend, s: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray]:
    """Unit blend ``b(s)`` on ``s`` in [0, 1] and its first two derivatives.

    ``"paper"``: ``(1 + sin(pi (s - 1/2))) / 2`` -- eq. (7), corrected: see docs/planner.md.
    ``"g2"``: the quintic ``10 s^3 - 15 s^4 + 6 s^5`` (zero slope and curvature at both ends).

    Parameters
    ----------
    method
        The blend, ``"paper"`` or ``"g2"``.
    s
        Normalised position in [0, 1].
    """
    if method == "paper":
        # eq. (7), corrected: see docs/planner.md
        phase = math.pi * (s - 0.5)
        b = 0.5 * (1.0 + np.sin(phase))
        db = 0.5 * math.pi * np.cos(phase)
        d2b = -0.5 * math.pi**2 * np.sin(phase)
        return b, db, d2b
    s2 = s * s
    b = s2 * s * (10.0 - 15.0 * s + 6.0 * s2)
    db = 30.0 * s2 * (1.0 - 2.0 * s + s2)
    d2b = 60.0 * s * (1.0 - 3.0 * s + 2.0 * s2)
    return b, db, d2b


def blend_third(method: Blend, s: FloatArray) -> FloatArray:
    """Third derivative of the unit blend (see :func:`blend`).

    Parameters
    ----------
    method
        The blend, ``"paper"`` or ``"g2"``.
    s
        Normalised position in [0, 1].
    """
    if method == "paper":
        result: FloatArray = -0.5 * math.pi**3 * np.cos(math.pi * (s - 0.5))
        return result
    return 60.0 * (1.0 - 6.0 * s + 6.0 * s * s)


@dataclass(frozen=True)
class Path:
    """A smoothed path ``y(x)`` with heading and curvature samples.

    Outside the transitions the path is flat; transition ``i`` blends from
    ``(x_start[i], y_start[i])`` to ``(x_end[i], y_end[i])``.

    Attributes
    ----------
    x, y
        Sample positions [m].
    psi
        Heading ``atan(dy/dx)`` at the samples [rad].
    kappa
        Curvature ``y'' / (1 + y'^2)^1.5`` at the samples [1/m].
    method
        Blend used: ``"paper"`` (eq. 7 corrected) or ``"g2"``; ``"qp"``: the piecewise-jerk
        optimizer's path (``spline``).
    y0
        Lateral position before the first transition [m].
    x_start, x_end, y_start, y_end
        Transition end points [m], sorted and non-overlapping (``"qp"``: the lane changes
        of the network's path, for reporting; the path itself is ``spline``).
    spline
        ``"qp"`` only: ``(n, 4)`` knots ``x, y, y', y''`` [m, m, -, 1/m]; between knots the
        third derivative is constant (``y''`` linear); beyond the ends the path is flat.
    """

    x: FloatArray
    y: FloatArray
    psi: FloatArray
    kappa: FloatArray
    method: PathMethod
    y0: float
    x_start: FloatArray
    x_end: FloatArray
    y_start: FloatArray
    y_end: FloatArray
    spline: FloatArray | None = None

    def evaluate(self, x: ArrayLike) -> tuple[FloatArray, FloatArray, FloatArray]:
        """Analytic ``y``, ``dy/dx`` and ``d2y/dx2`` at ``x`` [m] (vectorized).

        Parameters
        ----------
        x
            Positions along the road [m]; before the first sample the path holds ``y0``,
            after the last transition it holds the final ``y``.

        Returns
        -------
        y, dy, d2y
            Lateral position [m], slope [-] and second derivative [1/m], shaped like ``x``.
        """
        if self.spline is not None:
            y, dy, d2y, _ = evaluate_spline(self.spline, np.asarray(x, dtype=np.float64))
            return y, dy, d2y
        return evaluate_transitions(
            np.asarray(x, dtype=np.float64),
            self.method,  # type: ignore[arg-type]
            self.y0,
            self.x_start,
            self.x_end,
            self.y_start,
            self.y_end,
        )

    def evaluate_at(self, x: float) -> tuple[float, float, float]:
        """Scalar :meth:`evaluate`: ``y``, ``dy/dx``, ``d2y/dx2`` at one station ``x`` [m].

        The same piecewise rule and blend through the compiled leaf :func:`path_at` on
        :attr:`packed` (a controller evaluates the path several times per integration step;
        the batch runner runs the same function compiled).

        Parameters
        ----------
        x
            Station [m].
        """
        return path_at(x, self._packed_list)

    @cached_property
    def packed(self) -> FloatArray:
        """The path as the float array :func:`path_at` reads: ``[kind, n, y0]`` then ``n``
        rows of four (the spline's knots ``x, y, y', y''``, or the transitions'
        ``x_start, x_end, y_start, y_end``); kind :data:`PATH_SPLINE`, :data:`PATH_PAPER` or
        :data:`PATH_G2`."""
        if self.spline is not None:
            rows = np.asarray(self.spline[:, :4], dtype=np.float64)
            kind = PATH_SPLINE
        else:
            rows = np.column_stack([self.x_start, self.x_end, self.y_start, self.y_end])
            kind = PATH_PAPER if self.method == "paper" else PATH_G2
        return np.concatenate([[kind, float(len(rows)), float(self.y0)], rows.ravel()])

    @cached_property
    def _packed_list(self) -> list[float]:
        return [float(v) for v in self.packed]

    def third_derivative(self, x: ArrayLike) -> FloatArray:
        """Third derivative of ``y`` [1/m^2] at ``x`` [m]: the blends' (the ``"paper"``
        curvature also steps at the transition ends, see :meth:`curvature_steps`), or the
        spline's (constant between knots; at a knot, the piece to its right).

        Parameters
        ----------
        x
            Stations [m].
        """
        xs = np.asarray(x, dtype=np.float64)
        if self.spline is not None:
            return evaluate_spline(self.spline, xs)[3]
        out = np.zeros_like(xs)
        if self.x_start.size:
            idx = np.searchsorted(self.x_start, xs, side="right") - 1
            safe = np.maximum(idx, 0)
            inside = (idx >= 0) & (xs < self.x_end[safe])
            i = safe[inside]
            span = self.x_end[i] - self.x_start[i]
            rise = self.y_end[i] - self.y_start[i]
            s = (xs[inside] - self.x_start[i]) / span
            method: Blend = "paper" if self.method == "paper" else "g2"
            out[inside] = rise * blend_third(method, s) / span**3
        return out

    def curvature_steps(self) -> FloatArray:
        """Positions [m] where the curvature is discontinuous (unbounded jerk): the ends of
        the ``"paper"`` half-sine blends (``y''`` jumps from 0 to ``+-rise/2 (pi/L)^2``)."""
        if self.method != "paper":
            return np.zeros(0)
        return np.concatenate((self.x_start, self.x_end))

    def check_points(self) -> FloatArray:
        """Positions [m] that resolve the path's extremes: the samples, 65 points per
        transition (blends) or the knots and mid-knots (``"qp"``), sorted (cached)."""
        return self._check_points

    def check_derivatives(self) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray]:
        """:meth:`check_points` and the first three derivatives of ``y`` there (cached)."""
        return self._check_derivatives

    @cached_property
    def _check_derivatives(self) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray]:
        xs = self.check_points()
        if self.spline is not None:
            _, dy, d2y, d3y = evaluate_spline(self.spline, xs)
            return xs, dy, d2y, d3y
        _, dy, d2y = self.evaluate(xs)
        return xs, dy, d2y, self.third_derivative(xs)

    @cached_property
    def _check_points(self) -> FloatArray:
        """Positions [m] that resolve the path's extremes: the samples, 65 points per
        transition (blends) or the knots and mid-knots (``"qp"``), sorted."""
        parts = [self.x]
        if self.spline is not None:
            k = self.spline[:, 0]
            parts += [k, 0.5 * (k[1:] + k[:-1])]
        else:
            s = np.linspace(0.0, 1.0, 65)
            for a, b in zip(self.x_start, self.x_end, strict=True):
                parts.append(a + (b - a) * s)
        xs = np.unique(np.concatenate(parts))
        result: FloatArray = xs[(xs >= self.x[0]) & (xs <= self.x[-1])]
        return result

    @property
    def length(self) -> float:
        """Extent of the path along the road [m]."""
        return float(self.x[-1] - self.x[0])


def evaluate_transitions(
    x: FloatArray,
    method: Blend,
    y0: float,
    x_start: FloatArray,
    x_end: FloatArray,
    y_start: FloatArray,
    y_end: FloatArray,
) -> tuple[FloatArray, FloatArray, FloatArray]:
    """Evaluate a piecewise flat/blended path; see :meth:`Path.evaluate`.

    Parameters
    ----------
    x
        Stations [m].
    method
        The blend of the transitions.
    y0
        Lateral position before the first transition [m].
    x_start
        Start station of each transition [m].
    x_end
        End station of each transition [m].
    y_start
        Lateral position at each start [m].
    y_end
        Lateral position at each end [m].
    """
    levels = np.concatenate(([y0], y_end))
    idx = np.searchsorted(x_start, x, side="right") - 1
    y = levels[idx + 1]
    dy = np.zeros_like(x)
    d2y = np.zeros_like(x)
    if x_start.size == 0:
        return np.asarray(y, dtype=np.float64), dy, d2y
    safe = np.maximum(idx, 0)
    inside = (idx >= 0) & (x < x_end[safe])
    if np.any(inside):
        i = safe[inside]
        span = x_end[i] - x_start[i]
        rise = y_end[i] - y_start[i]
        b, db, d2b = blend(method, (x[inside] - x_start[i]) / span)
        y = np.array(y, dtype=np.float64)
        y[inside] = y_start[i] + rise * b
        dy[inside] = rise * db / span
        d2y[inside] = rise * d2b / span**2
    return np.asarray(y, dtype=np.float64), dy, d2y


def evaluate_spline(
    spline: FloatArray, x: FloatArray
) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray]:
    """y and its first three derivatives for the piecewise-cubic (constant-jerk) path with
    knots ``spline = [x, y, y', y'']``, at ``x`` [m]; flat (the end value) outside the knots.

    Parameters
    ----------
    spline
        Knots ``[x, y, y', y'']`` (rows).
    x
        Stations [m].
    """
    kx = spline[:, 0]
    n = kx.size
    jerk = np.diff(spline[:, 3]) / np.diff(kx)
    i = np.clip(np.searchsorted(kx, x, side="right") - 1, 0, n - 2)
    inside = (x >= kx[0]) & (x <= kx[-1])
    h = np.clip(x - kx[i], 0.0, kx[i + 1] - kx[i])
    y0, p0, c0, j = spline[i, 1], spline[i, 2], spline[i, 3], jerk[i]
    y = y0 + h * (p0 + h * (0.5 * c0 + h * j / 6.0))
    dy = p0 + h * (c0 + 0.5 * h * j)
    d2y = c0 + h * j
    y = np.where(x < kx[0], spline[0, 1], y)
    dy = np.where(inside, dy, 0.0)
    d2y = np.where(inside, d2y, 0.0)
    d3y = np.where(inside & (x < kx[-1]), j, 0.0)
    return y, dy, d2y, d3y


def blend_values(paper: bool, s: float) -> tuple[float, float, float]:
    """Scalar :func:`blend`: the unit blend at ``s`` and its first two derivatives.

    Parameters
    ----------
    paper
        True for eq. (7) corrected (``"paper"``), False for the quintic ``"g2"``.
    s
        Normalised position in [0, 1].
    """
    if paper:
        phase = math.pi * (s - 0.5)  # eq. (7), corrected: see docs/planner.md
        return (0.5 * (1.0 + math.sin(phase)), 0.5 * math.pi * math.cos(phase),
                -0.5 * math.pi**2 * math.sin(phase))
    s2 = s * s
    return (s2 * s * (10.0 - 15.0 * s + 6.0 * s2), 30.0 * s2 * (1.0 - 2.0 * s + s2),
            60.0 * s * (1.0 - 3.0 * s + 2.0 * s2))


def _last_at_or_before(x: float, p: Any, n: int, col: int) -> int:
    """``bisect_right`` over column ``col`` of the ``n`` packed rows, minus one."""
    lo, hi = 0, n
    while lo < hi:
        mid = (lo + hi) // 2
        if x < p[3 + _ROW * mid + col]:
            hi = mid
        else:
            lo = mid + 1
    return lo - 1


def path_at(x: float, p: Any) -> tuple[float, float, float]:
    """``y``, ``dy/dx`` and ``d2y/dx2`` of the packed path ``p`` (:attr:`Path.packed`) at
    station ``x`` [m] (scalar kernel, shared by :meth:`Path.evaluate_at` and the batch
    runner). Flat outside the knots or transitions.

    Parameters
    ----------
    x
        Station [m].
    p
        Packed path.
    """
    n = int(p[1])
    if p[0] == PATH_SPLINE:
        last = 3 + _ROW * (n - 1)
        if x < p[3]:
            return p[4], 0.0, 0.0
        if x > p[last]:
            return p[last + 1], 0.0, 0.0
        r = 3 + _ROW * min(max(_last_at_or_before(x, p, n, 0), 0), n - 2)
        y0, p0, c0 = p[r + 1], p[r + 2], p[r + 3]
        j = (p[r + _ROW + 3] - c0) / (p[r + _ROW] - p[r])  # constant jerk of the piece
        h = x - p[r]
        return (y0 + h * (p0 + h * (0.5 * c0 + h * j / 6.0)), p0 + h * (c0 + 0.5 * h * j),
                c0 + h * j)
    i = _last_at_or_before(x, p, n, 0)
    if i < 0:
        return p[2], 0.0, 0.0
    r = 3 + _ROW * i
    x0, x1, y0, y1 = p[r], p[r + 1], p[r + 2], p[r + 3]
    if x >= x1:
        return y1, 0.0, 0.0
    span, rise = x1 - x0, y1 - y0
    b, db, d2b = blend_values(p[0] == PATH_PAPER, (x - x0) / span)
    return y0 + rise * b, rise * db / span, rise * d2b / span**2
