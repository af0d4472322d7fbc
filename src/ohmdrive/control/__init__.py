"""Lateral controllers with one interface (:class:`Controller`)."""

from ohmdrive.control.backstepping import BacksteppingController, BacksteppingGains
from ohmdrive.control.base import Controller
from ohmdrive.control.ftc import RBFFaultTolerantController, RBFFTCGains
from ohmdrive.control.open_loop import OpenLoopController

__all__ = [
    "BacksteppingController",
    "BacksteppingGains",
    "Controller",
    "OpenLoopController",
    "RBFFTCGains",
    "RBFFaultTolerantController",
]
