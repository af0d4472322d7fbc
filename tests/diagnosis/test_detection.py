"""CUSUM and GLR against direct evaluations and Siegmund's approximation."""

from __future__ import annotations

import math

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from ohmdrive.diagnosis.calibration import TailFit, threshold
from ohmdrive.diagnosis.detection import cusum, cusum_statistic, glr, glr_statistic

SAMPLES = arrays(np.float64, st.integers(1, 60),
                 elements=st.floats(-5.0, 5.0, allow_nan=False, allow_infinity=False))


def _cusum_direct(x: np.ndarray, nu: float) -> np.ndarray:
    """O(n^2): g_k = max(0, max_j sum_{i=j..k} s_i) for each sign (B&N 1993 eq. 2.2.10)."""
    out = np.empty(len(x))
    for k in range(len(x)):
        best = 0.0
        for sign in (1.0, -1.0):
            for j in range(k + 1):
                best = max(best, float(np.sum(sign * nu * x[j: k + 1] - 0.5 * nu * nu)))
        out[k] = best
    return out


@settings(max_examples=60, deadline=None)
@given(x=SAMPLES, nu=st.floats(0.1, 3.0))
def test_cusum_recursion_is_the_direct_maximum(x: np.ndarray, nu: float) -> None:
    np.testing.assert_allclose(cusum_statistic(x, nu), _cusum_direct(x, nu), rtol=1e-9,
                               atol=1e-9)


@settings(max_examples=60, deadline=None)
@given(x=SAMPLES, window=st.integers(1, 20))
def test_glr_is_the_direct_maximum_over_the_window(x: np.ndarray, window: int) -> None:
    direct = [max(float(np.sum(x[j: k + 1])) ** 2 / (2 * (k + 1 - j))
                  for j in range(max(0, k + 1 - window), k + 1)) for k in range(len(x))]
    np.testing.assert_allclose(glr_statistic(x, window), direct, rtol=1e-9, atol=1e-9)


@settings(max_examples=40, deadline=None)
@given(x=SAMPLES, nu=st.floats(0.1, 3.0), h=st.floats(0.5, 10.0))
def test_cusum_restarts_after_each_alarm(x: np.ndarray, nu: float, h: float) -> None:
    """Each alarm is the first crossing of the statistic restarted after the previous one."""
    found = cusum(x, nu, h)
    begin = 0
    for k in found.alarms.tolist():
        g = cusum_statistic(x[begin:], nu)
        assert int(np.argmax(g > h)) + begin == k
        begin = k + 1
    assert not np.any(cusum_statistic(x[begin:], nu) > h)
    glr_found = glr(x, 5, h)
    assert np.all(np.diff(glr_found.alarms) >= 1)


def test_cusum_false_alarm_rate_is_siegmunds_on_white_noise() -> None:
    """Mean run length between alarms on N(0, 1) is Siegmund's ARL0 to 10 %.

    One-sided (B&N 1993 eq. 5.2.44): ``ARL0 = (exp(h') - h' - 1) / (nu^2/2)`` samples with
    ``h' = h + 1.166 nu``; the two-sided test alarms on either side, at twice the rate. The
    calibration's white-noise form ``a = ln(fs nu^2) - 1.166 nu``, ``b = 1`` then gives the
    threshold for a target interval.
    """
    nu, fs = 1.0, 100.0
    fit = TailFit(a=math.log(fs * nu * nu) - 1.166 * nu, b=1.0, source="theory")
    target = 5.0  # s between alarms of one channel
    h = threshold("cusum", target, 1, fit)
    hp = h + 1.166 * nu
    arl0 = 0.5 * (math.exp(hp) - hp - 1) / (nu * nu / 2)  # samples, two-sided
    x = np.random.default_rng(0).standard_normal(400_000)
    found = cusum(x, nu, h)
    measured = len(x) / found.alarms.size
    assert abs(measured / arl0 - 1) < 0.10
    assert abs(measured / fs / target - 1) < 0.25  # exp(h') dominates ARL0 at this h
