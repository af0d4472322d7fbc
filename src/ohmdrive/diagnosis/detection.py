"""Sequential change detection on a normalised residual (Basseville & Nikiforov 1993).

The residual ``x_k`` is N(0, 1) and white before a change; after it its mean is
``+-nu`` (CUSUM, a known minimum change) or unknown (GLR).

- CUSUM, two-sided (B&N 1993, eq. 2.2.11 with the Gaussian log-likelihood ratio
  ``s_k = nu x_k - nu^2/2``): ``g_k = max(0, g_{k-1} + s_k)``, one recursion per sign; the
  statistic is the larger of the two. Without restarts ``g_k = S_k - min_{j<=k} S_j``
  (``S_0 = 0``), the direct form tested against the recursion.
- GLR for a change in the mean of unknown size (B&N 1993, eq. 2.4.40), over a window of the
  last ``window`` samples: ``g_k = max_{k-W<j<=k} (sum_{i=j}^k x_i)^2 / (2 (k-j+1))``.

An alarm is raised when the statistic crosses the threshold; the detector then restarts
(the statistic is reset and no data before the alarm is used again), so alarms in a
fault-free run are the false alarms counted by the mean time between false alarms.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

import numpy as np
from numpy.typing import NDArray

FloatArray = NDArray[np.float64]
Method = Literal["cusum", "glr"]
METHODS: tuple[Method, ...] = ("cusum", "glr")


@dataclass(frozen=True)
class Detection:
    """One detector over one residual.

    Attributes
    ----------
    statistic : ndarray
        The decision statistic at every sample (reset after each alarm).
    alarms : ndarray of int
        Sample indices of the alarms.
    """

    statistic: FloatArray
    alarms: NDArray[np.int64]


def cusum_statistic(x: FloatArray, nu: float) -> FloatArray:
    """Two-sided CUSUM statistic of ``x`` without restarts (the recursion).

    Parameters
    ----------
    x
        Normalised residual: N(0, 1) and white before a change.
    nu
        CUSUM design change [standard deviations], > 0.
    """
    g_pos = g_neg = 0.0
    out = np.empty(len(x))
    half = 0.5 * nu * nu
    for k, xk in enumerate(x.tolist()):
        g_pos = max(0.0, g_pos + nu * xk - half)
        g_neg = max(0.0, g_neg - nu * xk - half)
        out[k] = max(g_pos, g_neg)
    return out


class CusumStream:
    """Two-sided CUSUM with restart, one sample at a time (the online monitor's detector).

    Parameters
    ----------
    nu
        Design change [standard deviations].
    threshold
        Alarm threshold.
    """

    def __init__(self, nu: float, threshold: float) -> None:
        self.nu, self.threshold, self._half = nu, threshold, 0.5 * nu * nu
        self.g_pos = self.g_neg = 0.0

    def update(self, xk: float) -> tuple[float, bool]:
        """The statistic after sample ``xk`` and whether it alarms (then it restarts).

        Parameters
        ----------
        xk
            The next sample of the normalised residual.
        """
        self.g_pos = max(0.0, self.g_pos + self.nu * xk - self._half)
        self.g_neg = max(0.0, self.g_neg - self.nu * xk - self._half)
        g = max(self.g_pos, self.g_neg)
        if g > self.threshold:
            self.g_pos = self.g_neg = 0.0
            return g, True
        return g, False


class GlrStream:
    """Windowed GLR with restart, one sample at a time: the statistic over the samples since
    the last restart, at most ``window`` of them (the offline :func:`glr` computes it from
    cumulative sums over the whole run; the tests check that both agree).

    Parameters
    ----------
    window
        Window [samples].
    threshold
        Alarm threshold.
    """

    def __init__(self, window: int, threshold: float) -> None:
        self.window, self.threshold = window, threshold
        self._buf: list[float] = []

    def update(self, xk: float) -> tuple[float, bool]:
        """The statistic after sample ``xk`` and whether it alarms (then it restarts).

        Parameters
        ----------
        xk
            The next sample of the normalised residual.
        """
        self._buf.append(xk)
        if len(self._buf) > self.window:
            del self._buf[0]
        tail = np.cumsum(self._buf[::-1])  # sums of the last 1, 2, ... samples
        g = float(np.max(tail * tail / (2.0 * np.arange(1, len(tail) + 1))))
        if g > self.threshold:
            self._buf.clear()
            return g, True
        return g, False


def stream(method: Method, threshold: float, nu: float, window: int
           ) -> CusumStream | GlrStream:
    """The online detector of ``method``.

    Parameters
    ----------
    method
        ``"cusum"`` (:class:`CusumStream`) or ``"glr"`` (:class:`GlrStream`).
    threshold
        Alarm threshold on the statistic.
    nu
        CUSUM design change [standard deviations] (unused by the GLR).
    window
        GLR window [samples] (unused by the CUSUM).
    """
    if method == "cusum":
        return CusumStream(nu, threshold)
    return GlrStream(window, threshold)


def cusum(x: FloatArray, nu: float, threshold: float) -> Detection:
    """Two-sided CUSUM with restart after each alarm.

    Parameters
    ----------
    x
        Normalised residual: N(0, 1) and white before a change.
    nu
        CUSUM design change [standard deviations], > 0.
    threshold
        Alarm threshold on the statistic.
    """
    det = CusumStream(nu, threshold)
    out = np.empty(len(x))
    alarms: list[int] = []
    for k, xk in enumerate(x.tolist()):
        out[k], hit = det.update(xk)
        if hit:
            alarms.append(k)
    return Detection(out, np.array(alarms, dtype=np.int64))


def glr_statistic(x: FloatArray, window: int) -> FloatArray:
    """Windowed GLR statistic of ``x`` without restarts (vectorised over the lags).

    Parameters
    ----------
    x
        Normalised residual: N(0, 1) and white before a change.
    window
        GLR window [samples], >= 1.
    """
    n = len(x)
    c = np.concatenate(([0.0], np.cumsum(x)))
    g = np.zeros(n)
    k = np.arange(n)
    for length in range(1, min(window, n) + 1):
        start = k + 1 - length  # window x[start..k]
        ok = start >= 0
        s = c[k[ok] + 1] - c[start[ok]]
        g[ok] = np.maximum(g[ok], s * s / (2.0 * length))
    return g


def glr(x: FloatArray, window: int, threshold: float) -> Detection:
    """Windowed GLR with restart after each alarm.

    Parameters
    ----------
    x
        Normalised residual: N(0, 1) and white before a change.
    window
        GLR window [samples], >= 1.
    threshold
        Alarm threshold on the statistic.
    """
    out = np.empty(len(x))
    alarms: list[int] = []
    begin = 0
    while begin < len(x):
        g = glr_statistic(x[begin:], window)
        above = np.flatnonzero(g > threshold)
        if above.size == 0:
            out[begin:] = g
            break
        stop = begin + int(above[0])
        out[begin: stop + 1] = g[: stop + 1 - begin]
        alarms.append(stop)
        begin = stop + 1
    return Detection(out, np.array(alarms, dtype=np.int64))


def detect(x: FloatArray, method: Method, threshold: float, nu: float, window: int
           ) -> Detection:
    """Run the ``method`` detector on the normalised residual ``x``.

    Parameters
    ----------
    x
        Normalised residual: N(0, 1) and white before a change.
    method
        ``"cusum"`` (:func:`cusum`) or ``"glr"`` (:func:`glr`).
    threshold
        Alarm threshold on the statistic.
    nu
        CUSUM design change [standard deviations] (unused by the GLR).
    window
        GLR window [samples] (unused by the CUSUM).
    """
    if method == "cusum":
        return cusum(x, nu, threshold)
    return glr(x, window, threshold)
