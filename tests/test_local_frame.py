"""The moving local frame that gives path controllers a curved road's geometry
(``ohmdrive.interop.commonroad.drive``), against a circle's analytic graph, and the curvature
feed-forward it delivers to LQR on that circle."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from ohmdrive.control.lqr import LQRController, LQRGains
from ohmdrive.interop.commonroad.drive import LocalFrameController, LocalPath
from ohmdrive.params import PRESETS
from ohmdrive.vehicle.base import Measurement

R = 40.0  # m, a left circle of centre (0, R) through the origin, heading 0 there (80 m of it)


def _circle(step: float = 0.25, angle: float = 2.0) -> LocalPath:
    a = np.arange(0.0, angle * R + 1e-9, step) / R
    return LocalPath(R * np.sin(a), R * (1.0 - np.cos(a)), a, np.full(a.size, 1.0 / R))


def _at(arc: float, offset: float = 0.0) -> tuple[float, float, float]:
    """Global position ``offset`` left of the circle at arc length ``arc``, and the heading."""
    a = arc / R
    return (R * math.sin(a) - offset * math.sin(a), R * (1.0 - math.cos(a)) + offset * math.cos(a),
            a)


@settings(max_examples=60, deadline=None)
@given(arc=st.floats(12.0, 40.0), offset=st.floats(-1.5, 1.5), x=st.floats(-8.0, 30.0))
def test_the_anchored_path_is_the_circles_graph(arc: float, offset: float, x: float) -> None:
    """Anchored at the car's foot point, the path is ``y = R - sqrt(R^2 - x^2)``: its slope
    ``x / sqrt(R^2 - x^2)`` and its ``y'' = R^2 / (R^2 - x^2)^1.5``, the curvature the laws'
    feed-forward reads (``kappa`` at ``x = 0``)."""
    path = _circle()
    for a in np.arange(0.0, arc, 5.0):  # the car drives there: each foot point is searched
        path.anchor(*_at(float(a), offset)[:2])  # near the one before (as in a run)
    px, py, _ = _at(arc, offset)
    path.anchor(px, py)
    # the foot point on the 0.25 m chords, not on the circle: its heading is the chord's
    # interpolated one, within h / (2 R) x (offset / R) of the radial foot's
    assert path.origin[2] == pytest.approx(arc / R, abs=2e-4)
    y, slope, curv = path.evaluate_at(x)
    root = math.sqrt(R * R - x * x)
    # the vertices lie on the circle; between them, and at the foot point on a chord, the
    # chords' sagitta h^2 / (8 R) = 2e-4 m (h = 0.25 m) each
    assert y == pytest.approx(R - root, abs=4e-4)
    assert slope == pytest.approx(x / root, abs=1e-4)
    assert curv == pytest.approx(R * R / root**3, rel=1e-3)


@pytest.mark.parametrize("vx", [8.0, 15.0, 25.0])
def test_on_the_circle_lqr_steers_its_curvature_feed_forward(vx: float) -> None:
    """A car on the circle with the path's heading, no side slip and the yaw rate ``Vx/R``
    has a zero LQR error state; what it steers is then the feed-forward alone,
    ``(L + K_us Vx^2) / R``."""
    params = PRESETS["commonroad2"]
    path = _circle()
    ctrl = LocalFrameController(LQRController(LQRGains(), params, path, (vx,)), path)
    for a in np.arange(0.0, 30.0, 5.0):
        path.anchor(*_at(float(a))[:2])
    px, py, heading = _at(30.0)
    m = Measurement(pos=py, vel=vx * math.sin(heading), yaw=heading, yaw_rate=vx / R, vy=0.0,
                    station=px, station_rate=vx * math.cos(heading), vx=vx, ax=0.0)
    v, _ = ctrl.evaluate(0.0, ctrl.initial_state(), m, None)
    expected = (params.wheelbase + params.understeer_gradient * vx**2) / R
    assert v == pytest.approx(expected, rel=1e-6)
