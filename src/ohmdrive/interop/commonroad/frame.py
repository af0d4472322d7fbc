"""A curvilinear (Frenet) frame along a reference polyline, vectorised.

The reference is a polyline with vertices ``P_i`` at arc lengths ``s_i`` and unit left normals
``n_i`` at the vertices (the normals of the vertex tangents, the mean of the adjacent segment
directions). Inside segment ``i`` a point is

    X(s, d) = P_i + t (P_{i+1} - P_i) + d ((1 - t) n_i + t n_{i+1}),   t = (s - s_i) / l_i,

a continuous map (a plain segment normal would tear the offset curve apart at every vertex on
the outer side of a bend). :meth:`Frame.to_frenet` inverts it exactly: ``t`` solves the
quadratic ``cross(q - t e, n_i + t m) = 0`` (``q = X - P_i``, ``e = P_{i+1} - P_i``,
``m = n_{i+1} - n_i``) and the segment with the smallest ``|d|`` wins. ``|d|`` is the
Euclidean distance to the polyline up to a factor ``cos(dtheta / 2)`` (``dtheta``: the
heading change across one segment), checked against shapely in the tests.
commonroad-clcs would be CommonRoad's own frame, but it pins ``osqp~=0.6.5`` (OSQP 1.x is the
project's QP solver; see docs/commonroad.md).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ohmdrive.errors import ScenarioError

FloatArray = NDArray[np.float64]
_CHUNK = 2048


def _cross(ax: FloatArray, ay: FloatArray, bx: FloatArray, by: FloatArray) -> FloatArray:
    out: FloatArray = ax * by - ay * bx
    return out


@dataclass(frozen=True, eq=False)
class Frame:
    """Curvilinear frame along the polyline ``(x, y)``.

    Attributes
    ----------
    x, y : ndarray, shape (M,)
        Vertices [m] (at least 2, no repeated points).
    s : ndarray, shape (M,)
        Arc length at the vertices [m], from 0.
    nx, ny : ndarray, shape (M,)
        Unit left normals at the vertices.
    theta : ndarray, shape (M,)
        Heading of the vertex tangents [rad], unwrapped.
    kappa : ndarray, shape (M,)
        Curvature ``dtheta/ds`` at the vertices [1/m] (central differences).
    """

    x: FloatArray
    y: FloatArray
    s: FloatArray
    nx: FloatArray
    ny: FloatArray
    theta: FloatArray
    kappa: FloatArray

    @classmethod
    def from_points(cls, x: ArrayLike, y: ArrayLike) -> Frame:
        """The frame along vertices ``(x, y)`` (consecutive duplicates removed)."""
        px = np.asarray(x, dtype=np.float64)
        py = np.asarray(y, dtype=np.float64)
        keep = np.concatenate([[True], np.hypot(np.diff(px), np.diff(py)) > 1e-9])
        px, py = px[keep], py[keep]
        if px.size < 2:
            raise ScenarioError("a reference path needs at least 2 distinct points",
                                key="route")
        seg = np.arctan2(np.diff(py), np.diff(px))
        seg = np.unwrap(seg)
        theta = np.empty(px.size)
        theta[0], theta[-1] = seg[0], seg[-1]
        theta[1:-1] = 0.5 * (seg[:-1] + seg[1:])
        s = np.concatenate([[0.0], np.cumsum(np.hypot(np.diff(px), np.diff(py)))])
        kappa = np.gradient(theta, s) if px.size > 2 else np.zeros(px.size)
        return cls(px, py, s, -np.sin(theta), np.cos(theta), theta, kappa)

    @property
    def length(self) -> float:
        """Arc length of the reference [m]."""
        return float(self.s[-1])

    def _segment(self, s: FloatArray) -> tuple[NDArray[np.intp], FloatArray]:
        i = np.clip(np.searchsorted(self.s, s, side="right") - 1, 0, self.s.size - 2)
        t = (s - self.s[i]) / (self.s[i + 1] - self.s[i])
        return i, t

    def to_global(self, s: ArrayLike, d: ArrayLike) -> tuple[FloatArray, FloatArray]:
        """Global ``(x, y)`` [m] of frame coordinates ``(s, d)`` [m] (broadcast together).

        Beyond the ends the first and last segments are extended.

        Parameters
        ----------
        s
            Arc length [m].
        d
            Lateral offset [m], positive to the left.
        """
        sa, da = np.broadcast_arrays(np.asarray(s, dtype=np.float64),
                                     np.asarray(d, dtype=np.float64))
        i, t = self._segment(sa)
        nx = (1.0 - t) * self.nx[i] + t * self.nx[i + 1]
        ny = (1.0 - t) * self.ny[i] + t * self.ny[i + 1]
        gx = self.x[i] + t * (self.x[i + 1] - self.x[i]) + da * nx
        gy = self.y[i] + t * (self.y[i + 1] - self.y[i]) + da * ny
        return gx, gy

    def to_frenet(self, x: ArrayLike, y: ArrayLike) -> tuple[FloatArray, FloatArray]:
        """Frame coordinates ``(s, d)`` [m] of global points ``(x, y)`` [m] (exact inverse of
        :meth:`to_global`; ``d`` positive to the left).

        Points beyond the ends get ``s < 0`` or ``s > length`` on the extended end segments.

        Parameters
        ----------
        x
            Global x [m].
        y
            Global y [m].
        """
        px, py = np.broadcast_arrays(np.asarray(x, dtype=np.float64),
                                     np.asarray(y, dtype=np.float64))
        shape = px.shape
        fx, fy = px.ravel(), py.ravel()
        s_out = np.empty(fx.size)
        d_out = np.empty(fx.size)
        for a in range(0, fx.size, _CHUNK):
            s_out[a:a + _CHUNK], d_out[a:a + _CHUNK] = self._project(fx[a:a + _CHUNK],
                                                                     fy[a:a + _CHUNK])
        return s_out.reshape(shape), d_out.reshape(shape)

    def _project(self, px: FloatArray, py: FloatArray) -> tuple[FloatArray, FloatArray]:
        ax, ay = self.x[:-1], self.y[:-1]
        ex, ey = np.diff(self.x), np.diff(self.y)
        n0x, n0y = self.nx[:-1], self.ny[:-1]
        mx, my = np.diff(self.nx), np.diff(self.ny)
        qx = px[:, None] - ax[None, :]
        qy = py[:, None] - ay[None, :]
        # cross(q - t e, n0 + t m) = 0  ->  qa t^2 + qb t + qc = 0
        qa = np.broadcast_to(-_cross(ex, ey, mx, my), qx.shape)
        qb = _cross(qx, qy, mx, my) - _cross(ex, ey, n0x, n0y)
        qc = _cross(qx, qy, n0x, n0y)
        with np.errstate(divide="ignore", invalid="ignore"):
            disc = np.sqrt(np.maximum(qb * qb - 4.0 * qa * qc, 0.0))
            lin = -qc / qb
            small = np.abs(qa) * 1e6 < np.abs(qb) + 1e-300
            # the root near the linear one: t = 2c / (-b -+ sqrt(disc)), stable form
            root = np.where(small, lin, 2.0 * qc / (-qb - np.sign(qb) * disc))
        t = root
        nx = n0x + t * mx
        ny = n0y + t * my
        rx, ry = qx - t * ex, qy - t * ey
        dd = (rx * nx + ry * ny) / (nx * nx + ny * ny)
        last = ax.size - 1
        lo = np.zeros(ax.size)
        hi = np.ones(ax.size)
        lo[0], hi[last] = -np.inf, np.inf  # the end segments extend
        ok = np.isfinite(t) & (t >= lo - 1e-12) & (t <= hi + 1e-12) & np.isfinite(dd)
        score = np.where(ok, np.abs(dd), np.inf)
        j = np.argmin(score, axis=1)
        rows = np.arange(px.size)
        tj = t[rows, j]
        seg_len = self.s[j + 1] - self.s[j]
        none = ~np.isfinite(score[rows, j])
        if none.any():  # no valid foot point (far inside a sharp bend): nearest vertex
            k = np.argmin(np.hypot(px[none, None] - self.x, py[none, None] - self.y), axis=1)
            jj = np.minimum(k, last)
            j[none], tj[none] = jj, np.where(k > last, 1.0, 0.0)
            seg_len = self.s[j + 1] - self.s[j]
            n_x = (1 - tj[none]) * self.nx[jj] + tj[none] * self.nx[jj + 1]
            n_y = (1 - tj[none]) * self.ny[jj] + tj[none] * self.ny[jj + 1]
            bx = self.x[jj] + tj[none] * ex[jj]
            by = self.y[jj] + tj[none] * ey[jj]
            dd[rows[none], j[none]] = (px[none] - bx) * n_x + (py[none] - by) * n_y
        return self.s[j] + tj * seg_len, dd[rows, j]

    def heading(self, s: ArrayLike) -> FloatArray:
        """Tangent heading [rad] at arc length ``s`` (linear between vertices).

        Parameters
        ----------
        s
            Arc length [m].
        """
        out: FloatArray = np.interp(np.asarray(s, dtype=np.float64), self.s, self.theta)
        return out

    def curvature(self, s: ArrayLike) -> FloatArray:
        """Curvature [1/m] at arc length ``s`` (linear between vertices).

        Parameters
        ----------
        s
            Arc length [m].
        """
        out: FloatArray = np.interp(np.asarray(s, dtype=np.float64), self.s, self.kappa)
        return out
