"""Track a global planned path in closed loop: ohmdrive's controllers in a moving local frame.

ohmdrive's controllers track a path ``y(X)`` on a straight road. On a curved road the path
turns through any heading, so :class:`LocalFrameController` re-expresses, at every
evaluation, the car and the path in the Cartesian frame tangent to the path at the car's
foot point: there the path is a graph ``y(x)`` again (``y(0) = 0``, ``y'(0) = 0``,
``y''(0) = kappa``: the path curvature) and the car's measurement is rotated into it. The
inner controller and its :class:`~ohmdrive.reference.PathReference` see exactly the
geometry of the path near the car, its curvature included, so every feed-forward their laws
carry (LQR's ``(L + K_us Vx^2) kappa``, the backstepping designs' ``x_d'' = kappa X'^2``,
pure pursuit's goal point, Stanley's path heading) uses the real curvature.
The plant runs in the global CommonRoad frame.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ohmdrive.control.base import Controller
from ohmdrive.reference import PathReference, Reference, ReferenceSample
from ohmdrive.sim.simulate import ClosedLoop
from ohmdrive.vehicle.base import Measurement

FloatArray = NDArray[np.float64]
_WINDOW = 60  # samples (0.25 m apart) searched around the previous foot point
#: Samples of the path seen from the anchored frame, behind and ahead of the foot point
#: (10 m and 80 m): ahead covers the MPC's prediction horizon (1.5 s at up to 50 m/s)
_BEHIND, _AHEAD = 40, 320


class LocalPath:
    """A global path ``(x, y, psi, kappa)`` seen from a frame anchored on it.

    :meth:`anchor` moves the frame to the foot point of a global position; :meth:`evaluate_at`
    then gives ``y``, ``dy/dx`` and ``d2y/dx2`` of the path at local abscissa ``x``
    (the :class:`~ohmdrive.reference.LateralPath` protocol).

    Parameters
    ----------
    x
        Global x of the path's vertices [m].
    y
        Global y of the vertices [m].
    psi
        Heading at the vertices [rad].
    kappa
        Curvature at the vertices [1/m].
    """

    def __init__(self, x: FloatArray, y: FloatArray, psi: FloatArray, kappa: FloatArray
                 ) -> None:
        self.x, self.y, self.psi, self.kappa = x, y, psi, kappa
        self.i0 = 0
        self.origin = (float(x[0]), float(y[0]), float(psi[0]))
        self._lx = np.zeros(x.size)
        self._ly = np.zeros(x.size)
        self._lo, self._hi = 0, x.size

    def foot(self, px: float, py: float) -> tuple[int, float, float, float, float]:
        """Segment, foot point ``(x, y)``, heading and signed offset of ``(px, py)``.

        Parameters
        ----------
        px
            Global x of the point [m].
        py
            Global y of the point [m].
        """
        lo = max(self.i0 - _WINDOW, 0)
        hi = min(self.i0 + _WINDOW, self.x.size - 1)
        ax, ay = self.x[lo:hi], self.y[lo:hi]
        ex, ey = self.x[lo + 1:hi + 1] - ax, self.y[lo + 1:hi + 1] - ay
        ll = ex * ex + ey * ey
        t = np.clip(((px - ax) * ex + (py - ay) * ey) / ll, 0.0, 1.0)
        dist = np.hypot(ax + t * ex - px, ay + t * ey - py)
        k = int(np.argmin(dist))
        i, tk = lo + k, float(t[k])
        fx, fy = float(ax[k] + tk * ex[k]), float(ay[k] + tk * ey[k])
        heading = float(self.psi[i] + tk * (self.psi[i + 1] - self.psi[i]))
        offset = -(px - fx) * math.sin(heading) + (py - fy) * math.cos(heading)
        return i, fx, fy, heading, offset

    def anchor(self, px: float, py: float) -> None:
        """Anchor the local frame at the foot point of ``(px, py)``.

        Parameters
        ----------
        px
            Global x of the point [m].
        py
            Global y of the point [m].
        """
        i, fx, fy, heading, _ = self.foot(px, py)
        self.i0 = i
        self.origin = (fx, fy, heading)
        lo, hi = max(i - _BEHIND, 0), min(i + _AHEAD, self.x.size)
        c, s = math.cos(heading), math.sin(heading)
        dx, dy = self.x[lo:hi] - fx, self.y[lo:hi] - fy
        lx, ly = dx * c + dy * s, -dx * s + dy * c
        # the path is a graph y(x) only while x increases: cut where it turns back
        back = np.flatnonzero(np.diff(lx) <= 0.0)
        first = int(back[back < i - lo][-1]) + 1 if np.any(back < i - lo) else 0
        ahead = back[back >= i - lo]
        last = max(int(ahead[0]) + 1, min(i - lo + 2, lx.size)) if ahead.size else lx.size
        self._lx, self._ly = lx[first:last], ly[first:last]
        self._lo, self._hi = lo + first, lo + last

    def evaluate_at(self, x: float) -> tuple[float, float, float]:
        """``y``, ``dy/dx`` and ``d2y/dx2`` of the path at local abscissa ``x`` (anchored frame).

        Parameters
        ----------
        x
            Local abscissa [m].
        """
        lx = self._lx
        k = int(np.searchsorted(lx, x)) - 1
        k = min(max(k, 0), lx.size - 2)
        span = lx[k + 1] - lx[k]
        u = (x - lx[k]) / span if span > 1e-12 else 0.0
        j = self._lo + k
        y = float(self._ly[k] + u * (self._ly[k + 1] - self._ly[k]))
        rel = float(self.psi[j] + u * (self.psi[j + 1] - self.psi[j])) - self.origin[2]
        rel = max(min(rel, 1.4), -1.4)  # the graph y(x) holds to about +-80 degrees
        slope = math.tan(rel)
        kap = float(self.kappa[j] + u * (self.kappa[j + 1] - self.kappa[j]))
        return y, slope, kap * (1.0 + slope * slope) ** 1.5

    def evaluate(self, x: ArrayLike) -> tuple[FloatArray, FloatArray, FloatArray]:
        """``y``, ``dy/dx`` and ``d2y/dx2`` at local abscissae ``x`` of the anchored frame.

        Parameters
        ----------
        x
            Local abscissae [m].
        """
        xs = np.atleast_1d(np.asarray(x, dtype=np.float64))
        vals = np.array([self.evaluate_at(float(v)) for v in xs])
        return vals[:, 0], vals[:, 1], vals[:, 2]

    def to_local(self, m: Measurement) -> Measurement:
        """``m`` (global pose) in the anchored frame.

        Parameters
        ----------
        m
            Measurement with the global pose.
        """
        fx, fy, heading = self.origin
        c, s = math.cos(heading), math.sin(heading)
        dx, dy = m.station - fx, m.pos - fy
        yaw = m.yaw - heading
        cy, sy = math.cos(yaw), math.sin(yaw)
        return Measurement(pos=-dx * s + dy * c, vel=m.vx * sy + m.vy * cy, yaw=yaw,
                           yaw_rate=m.yaw_rate, vy=m.vy, station=dx * c + dy * s,
                           station_rate=m.vx * cy - m.vy * sy, vx=m.vx, ax=m.ax)


class LocalFrameController(Controller):
    """Run ``inner`` (built on ``path``) in the frame tangent to the path at the car.

    Parameters
    ----------
    inner
        The path controller (built on ``path``).
    path
        The path, anchored at the car at every evaluation.
    """

    def __init__(self, inner: Controller, path: LocalPath) -> None:
        self.inner, self.path = inner, path
        self.kind = inner.kind
        self.state_names = inner.state_names
        self._reference = PathReference(path)

    def initial_state(self) -> FloatArray:
        return self.inner.initial_state()

    def _local(self, t: float, m: Measurement) -> tuple[Measurement, ReferenceSample]:
        """``m`` and the path's reference in the frame anchored at the car's foot point."""
        self.path.anchor(m.station, m.pos)
        local = self.path.to_local(m)
        return local, self._reference.sample(t, local)

    def sample(self, t: float, m: Measurement, ref: ReferenceSample | None) -> None:
        """The inner controller's sample (the MPCs solve their QP here), in the frame
        anchored at the car.

        Parameters
        ----------
        t
            Time of the step [s].
        m
            Measurement with the global pose, at the start of the step.
        ref
            Reference sample (unused: the inner controller tracks the path).
        """
        self.inner.sample(t, *self._local(t, m))

    def diagnostics(self) -> dict[str, float]:
        """The inner controller's run counters (MPC: solves, slack steps, fallbacks)."""
        return self.inner.diagnostics()

    def evaluate(self, t: float, z: FloatArray, m: Measurement, ref: ReferenceSample | None
                 ) -> tuple[float, FloatArray]:
        """The inner controller's command and state derivative, in the frame anchored at the car.

        Parameters
        ----------
        t
            Time [s].
        z
            Controller state.
        m
            Measurement with the global pose.
        ref
            Reference sample (unused: the inner controller tracks the path).
        """
        return self.inner.evaluate(t, z, *self._local(t, m))


@dataclass(frozen=True)
class FootPointReference(Reference):
    """The global ``Y`` of the path's foot point (for the run's ``y_ref`` and ``error``).

    Attributes
    ----------
    path
        The path.
    """

    path: LocalPath

    def sample(self, t: float, m: Measurement) -> ReferenceSample:
        """The global ``Y`` of the foot point of the car on the path (derivatives NaN: not used).

        Parameters
        ----------
        t
            Time [s].
        m
            Measurement with the global pose.
        """
        _, _, fy, _, _ = self.path.foot(m.station, m.pos)
        return ReferenceSample(fy, math.nan, math.nan)


@dataclass(frozen=True)
class GlobalClosedLoop(ClosedLoop):
    """A closed loop that starts at a global pose ``(x0, y0, psi0)``, at rest laterally.

    Attributes
    ----------
    x0
        Initial global x [m].
    y0
        Initial global y [m].
    psi0
        Initial heading [rad].
    _names
        Names of the plant states set to ``x0, y0, psi0`` (internal).
    """

    x0: float = 0.0
    y0: float = 0.0
    psi0: float = 0.0
    _names: tuple[str, ...] = field(default=("X", "Y", "psi"), repr=False)

    def initial_state(self) -> FloatArray:
        plant = self.model.initial_state()
        for name, value in zip(self._names, (self.x0, self.y0, self.psi0), strict=True):
            plant[self.model.index(name)] = value
        return np.concatenate([plant, np.zeros(len(self.actuator.state_names)),
                               self.controller.initial_state()])
