"""The ``[diagnosis]`` scenario table.

Keys: ``enabled`` (bool, default true), ``method`` (``"cusum"`` or ``"glr"``, default
``"cusum"``), ``false_alarm_interval`` (s, > 0, default 3600: the target mean time between
false alarms), ``reconfigure`` (bool, default false: with true the monitor runs online
in the closed loop and the controller switches to the estimator's value of an isolated
faulty sensor, :mod:`ohmdrive.diagnosis.online`) and ``estimator`` (``"kf"``, the
steady-state Kalman filters on the linear bicycle, or ``"ekf"``, the extended ones on the
plant's own tyre model; default ``"kf"``: the thresholds are calibrated for it).
"""

from __future__ import annotations

from ohmdrive.diagnosis.detection import METHODS
from ohmdrive.diagnosis.monitor import ESTIMATORS, DiagnosisConfig, check_supported
from ohmdrive.schema import Table, build


def parse_diagnosis(table: Table, model: str) -> DiagnosisConfig | None:
    """The monitor options of a ``[diagnosis]`` table on plant ``model`` (None: disabled).

    Parameters
    ----------
    table
        The ``[diagnosis]`` table of the scenario file.
    model
        Vehicle model kind of the scenario (``vehicle.model``); an enabled monitor needs
        ``"bicycle"`` or ``"nonlinear"``.
    """
    enabled = table.boolean("enabled", True)
    method = table.choice("method", METHODS, "cusum")
    interval = table.number("false_alarm_interval", 3600.0)
    reconfigure = table.boolean("reconfigure", False)
    estimator = table.choice("estimator", ESTIMATORS, "kf")
    table.done()
    if not enabled:
        return None
    check_supported(model)
    return build(DiagnosisConfig, table.prefix, method=method,
                 false_alarm_interval=interval, reconfigure=reconfigure, estimator=estimator)
