"""Detector thresholds from a target mean time between false alarms.

For a CUSUM on white N(0, 1) data the mean time between false alarms grows exponentially
with the threshold (Siegmund's approximation, B&N 1993 eq. 5.2.44:
``ARL0 = (exp(h') - h' - 1) / (nu^2 / 2)`` samples, ``h' = h + 1.166 nu``, one-sided; half
that for the two-sided test, ``tests/diagnosis/test_detection.py``), and so does the GLR's.
Real residuals are coloured and heavier-tailed (model mismatch), so the rate of alarms of one
residual channel is modelled as ``rate(h) = exp(a - b h)`` per second, with ``a`` and
``b`` fitted on fault-free runs of the realistic setup (nonlinear tyres, 50 ms actuator lag,
sensor noise and delay, lane changes and winding roads at 10-25 m/s) by
``benchmarks/bench_diagnosis_hours.py calibrate``.
The monitor watches ``n`` channels and alarms on any, so each channel gets the rate
``1 / (n T)`` for a target ``T`` of the whole monitor:
``h = (a + ln(n T)) / b``.

The adaptive law's residual (rbf-ftc only, :func:`~ohmdrive.diagnosis.monitor.adaptive_alarms`)
is not an innovation: it is the change over a window of the steering offset ``h^ / theta^``
the law compensates, normalised by its fault-free RMS (:data:`ADAPTIVE`'s ``scale``), and its
own tail fit gives its threshold the same way (``benchmarks/bench_diagnosis_hours.py
adaptive``, on the ``calib`` runs through the batch runner).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from types import MappingProxyType


@dataclass(frozen=True)
class TailFit:
    """``rate(h) = exp(a - b h)`` alarms per second of one residual channel.

    Attributes
    ----------
    a : float
        Log rate [ln(1/s)] at ``h = 0``.
    b : float
        Decay per unit of threshold, > 0.
    source : str
        Where the numbers come from.
    """

    a: float
    b: float
    source: str


# fitted by `python benchmarks/bench_diagnosis_hours.py calibrate` on its `calib` seed set
# (docs/diagnosis.md): 150 fault-free runs, lane changes and winding roads at 10-25 m/s
CALIBRATION: MappingProxyType[str, TailFit] = MappingProxyType({
    "cusum": TailFit(a=-2.859, b=0.210, source="150 fault-free runs, 0.40 h, calib seeds"),
    "glr": TailFit(a=0.708, b=0.492, source="150 fault-free runs, 0.40 h, calib seeds"),
})


@dataclass(frozen=True)
class AdaptiveFit:
    """Normalisation and tail of the adaptive law's residual.

    Attributes
    ----------
    scale : float
        Fault-free RMS [rad] of the change of ``h^ / theta^`` over the design window
        (:attr:`~ohmdrive.diagnosis.monitor.DiagnosisConfig.adaptive_window`).
    tail : TailFit
        Alarm rate of its windowed test per second against the normalised threshold.
    """

    scale: float
    tail: TailFit


# fitted by `python benchmarks/bench_diagnosis_hours.py adaptive` (docs/diagnosis.md) on the
# same 150 fault-free `calib` runs (0.40 h), window 0.5 s: scale 0.000746 rad, alarms at
# normalised levels 3-4.5 fitted (172, 90, 47, 12 alarms; 2 at 5, none at 5.5)
ADAPTIVE = AdaptiveFit(scale=7.457e-4, tail=TailFit(
    a=3.212, b=1.727, source="150 fault-free runs, 0.40 h, calib seeds, window 0.5 s"))


def threshold(method: str, false_alarm_interval: float, channels: int,
              fit: TailFit | None = None) -> float:
    """Threshold of each channel's detector for a monitor-wide mean time between false
    alarms of ``false_alarm_interval`` [s] over ``channels`` channels:
    ``h = (a + ln(n T)) / b``, at least 0.

    Parameters
    ----------
    method
        ``"cusum"`` or ``"glr"``: which fit of :data:`CALIBRATION` to use.
    false_alarm_interval
        Target mean time ``T`` [s] between false alarms of the whole monitor, > 0.
    channels
        Number ``n`` of channels sharing the false-alarm budget, >= 1.
    fit
        A tail fit to use instead of the calibrated one of ``method``.
    """
    f = fit if fit is not None else CALIBRATION[method]
    return max(0.0, (f.a + math.log(channels * false_alarm_interval)) / f.b)


def adaptive_threshold(false_alarm_interval: float, channels: int,
                       fit: TailFit | None = None) -> float:
    """Threshold of the adaptive law's residual test (normalised by ``ADAPTIVE.scale``) for
    a monitor-wide mean time between false alarms of ``false_alarm_interval`` [s] over
    ``channels`` tests: ``h = (a + ln(n T)) / b`` with :data:`ADAPTIVE`'s tail, at least 0.

    Parameters
    ----------
    false_alarm_interval
        Target mean time ``T`` [s] between false alarms of the whole monitor, > 0.
    channels
        Number ``n`` of tests sharing the false-alarm budget, >= 1.
    fit
        A tail fit to use instead of the calibrated one.
    """
    f = fit if fit is not None else ADAPTIVE.tail
    return max(0.0, (f.a + math.log(channels * false_alarm_interval)) / f.b)
