"""Isolation: from the set of residuals that fired to a fault label.

The residual bank is a generalised observer scheme (Frank 1990): besides the filter on all
three measured signals (detection only), one filter per signal left out. The filter that
leaves out signal ``s`` is driven by the nominal steering angle and the other two signals
only, so a fault on ``s`` cannot reach its residual; a fault on any other signal or on the
actuator can. The theoretical fault-signature matrix (1: the residual is sensitive to the
fault, 0: it is decoupled from it by construction):

==============  ========  ==========  ========
fault           ``no-y``  ``no-psi``  ``no-r``
==============  ========  ==========  ========
actuator        1         1           1
sensor ``y``    0         1           1
sensor ``psi``  1         0           1
sensor ``r``    1         1           0
==============  ========  ==========  ========

The columns are distinct, so the four fault classes are isolable under single faults.
What a sensor fault's kind is (bias, drift or stuck value) the signature does not say.
Besides the bank, each noisy sensor has a stuck test (a noisy sensor that stops varying is
stuck: :func:`~ohmdrive.diagnosis.monitor.stuck_statistic`); it reads that sensor alone, so
its alarm isolates by itself (``sensor-stuck:S``). Any other sensor fault is labelled
``sensor-bias:S`` by the signature; every actuator fault kind is ``actuator``.

With the adaptive controller (rbf-ftc) the monitor has one more residual, the change of the
steering offset its adaptive law compensates (``h^ / theta^``,
:func:`~ohmdrive.diagnosis.monitor.adaptive_alarms`): an actuator-fault residual. The design
*assumes* it insensitive to sensor faults (signature column: actuator 1, every sensor 0),
which holds only approximately: the law adapts on the tracking error computed from the
measured signals, so a sensor fault that makes the controller steer (a ``y`` bias above all)
moves ``h^`` too. So it never overrides the bank, whose decoupling is exact by construction:
it labels ``actuator`` only a signature the bank cannot isolate (no exact match of its three
columns, including none fired), see :func:`classify`.
"""

from __future__ import annotations

from types import MappingProxyType

from ohmdrive.diagnosis.estimators import SIGNALS

DETECTION_GROUP = "all"
ADAPTIVE_GROUP = "adaptive"  # the adaptive law's residual (rbf-ftc only): alarm_adaptive
STUCK_PREFIX = "stuck-"  # the stuck test of signal S raises alarm_stuck-S
ISOLATION_GROUPS = ("no-y", "no-psi", "no-r")
GROUPS: MappingProxyType[str, tuple[str, ...]] = MappingProxyType({
    DETECTION_GROUP: SIGNALS,
    **{f"no-{s}": tuple(o for o in SIGNALS if o != s) for s in SIGNALS},
})
# fault class -> which isolation residuals fire (ISOLATION_GROUPS order)
SIGNATURES: MappingProxyType[str, tuple[int, int, int]] = MappingProxyType({
    "actuator": (1, 1, 1),
    "sensor:y": (0, 1, 1),
    "sensor:psi": (1, 0, 1),
    "sensor:r": (1, 1, 0),
})


def isolate(fired: tuple[int, int, int]) -> str | None:
    """The fault class whose signature is ``fired`` exactly, else None (not isolated).

    Parameters
    ----------
    fired
        Whether each isolation residual fired (1) or not (0), in the order of
        :data:`ISOLATION_GROUPS` (``no-y``, ``no-psi``, ``no-r``).
    """
    for label, signature in SIGNATURES.items():
        if signature == fired:
            return label
    return None


def classify(fired: tuple[int, int, int], stuck: tuple[str, ...] = (),
             adaptive: bool = False) -> str | None:
    """The reported label from the isolation signature ``fired``, the signals whose
    stuck test fired and whether the adaptive law's residual fired: ``sensor-stuck:S`` when
    exactly one stuck test fired (that test reads sensor ``S`` alone, so it isolates by
    itself), else ``actuator`` or ``sensor-bias:S`` by the bank's signature, else
    ``actuator`` if the adaptive residual fired (an actuator-fault residual, assumed
    insensitive to sensor faults: it decides only where the bank cannot), else None.

    Parameters
    ----------
    fired
        Whether each isolation residual fired (1) or not (0), in the order of
        :data:`ISOLATION_GROUPS` (``no-y``, ``no-psi``, ``no-r``).
    stuck
        The signals (``"y"``, ``"psi"``, ``"r"``) whose stuck test fired.
    adaptive
        Whether the adaptive law's residual fired.
    """
    if len(stuck) == 1:
        return f"sensor-stuck:{stuck[0]}"
    fault_class = isolate(fired)
    if fault_class is None and adaptive:
        return "actuator"
    if fault_class is None or fault_class == "actuator":
        return fault_class
    return f"sensor-bias:{fault_class.split(':')[1]}"
