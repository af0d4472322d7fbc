"""The controller registry: one place that maps a ``controller.kind`` to its component.

Each entry gives the gains dataclass (whose fields are the kind's ``[controller]`` keys),
the factory that builds the controller from a :class:`ControllerContext`, whether the kind
tracks a planned path (then it needs ``reference.kind = "lane-change"``) and a one-line
summary for the docs. The scenario schema, the CLI choices and the table in
``docs/scenarios.md`` derive from it. A new kind is its own module plus one line here.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass, fields
from types import MappingProxyType
from typing import Any

from ohmdrive.control.backstepping import BacksteppingController, BacksteppingGains
from ohmdrive.control.base import Controller
from ohmdrive.control.context import ControllerContext
from ohmdrive.control.ftc import RBFFaultTolerantController, RBFFTCGains
from ohmdrive.control.lqi import LQIGains, build_lqi
from ohmdrive.control.lqr import LQRController, LQRGains
from ohmdrive.control.mpc import MPCGains, OffsetFreeMPCGains, build_mpc, build_offset_free_mpc
from ohmdrive.control.open_loop import OpenLoopController
from ohmdrive.control.pure_pursuit import PurePursuitController, PurePursuitGains
from ohmdrive.control.smc import SlidingModeController, SMCGains
from ohmdrive.control.smc_integral import build_smc_integral
from ohmdrive.control.stanley import StanleyController, StanleyGains
from ohmdrive.vehicle.base import lateral_coefficients


@dataclass(frozen=True)
class ControllerSpec:
    """A registered controller kind.

    Attributes
    ----------
    kind
        The ``controller.kind`` key.
    gains
        The kind's gains dataclass (None for open loop).
    factory
        Builds the controller from a :class:`~ohmdrive.control.context.ControllerContext`.
    needs_path
        Whether the kind tracks a planned path (path controllers).
    summary
        One-line description (docs and CLI help).
    """

    kind: str
    gains: type[Any] | None
    factory: Callable[[ControllerContext], Controller]
    needs_path: bool
    summary: str

    @property
    def gain_keys(self) -> tuple[str, ...]:
        """The ``[controller]`` keys of this kind (its gains' fields)."""
        return () if self.gains is None else tuple(f.name for f in fields(self.gains))


def _rbf_ftc(ctx: ControllerContext) -> Controller:
    g = ctx.gains
    c = lateral_coefficients(ctx.params, ctx.vx)
    gain = c.g1 + g.preview_time * ctx.vx * c.g2  # the tracked point's
    return RBFFaultTolerantController(g, gain, ctx.limits, ctx.model.nominal_drift,
                                      ctx.model.nominal_yaw_drift)


def _backstepping(ctx: ControllerContext) -> Controller:
    return BacksteppingController(ctx.gains, ctx.model.nominal_drift,
                                  ctx.model.nominal_yaw_drift)


def _smc(ctx: ControllerContext) -> Controller:
    return SlidingModeController(ctx.gains, ctx.model.nominal_drift, ctx.model.nominal_yaw_drift)


def _open_loop(ctx: ControllerContext) -> Controller:
    return OpenLoopController(ctx.manoeuvre)


def _pure_pursuit(ctx: ControllerContext) -> Controller:
    return PurePursuitController(ctx.gains, ctx.params, ctx.require_path("pure-pursuit"))


def _stanley(ctx: ControllerContext) -> Controller:
    return StanleyController(ctx.gains, ctx.params, ctx.require_path("stanley"))


def _lqr(ctx: ControllerContext) -> Controller:
    return LQRController(ctx.gains, ctx.params, ctx.require_path("lqr"), ctx.speed_range)


_SPECS = (
    ControllerSpec("backstepping", BacksteppingGains, _backstepping, False,
                   "classic model-based backstepping (the paper's comparison)"),
    ControllerSpec("rbf-ftc", RBFFTCGains, _rbf_ftc, False,
                   "adaptive RBF fault-tolerant backstepping (eqs. 13-18, corrected)"),
    ControllerSpec("open-loop", None, _open_loop, False,
                   "the step-steer manoeuvre's steering profile"),
    ControllerSpec("pure-pursuit", PurePursuitGains, _pure_pursuit, True,
                   "geometric pure pursuit (Coulter 1992)"),
    ControllerSpec("stanley", StanleyGains, _stanley, True,
                   "Stanley front-axle cross-track law (Thrun et al. 2006)"),
    ControllerSpec("lqr", LQRGains, _lqr, True,
                   "gain-scheduled LQR with curvature feedforward"),
    ControllerSpec("smc", SMCGains, _smc, False,
                   "boundary-layer sliding-mode control (Slotine and Li 1991)"),
    ControllerSpec("lqi", LQIGains, build_lqi, True,
                   "LQR with integral action on the lateral error"),
    ControllerSpec("smc-integral", SMCGains, build_smc_integral, False,
                   "sliding-mode control with an integral sliding surface"),
    ControllerSpec("mpc", MPCGains, build_mpc, True,
                   "linear time-varying MPC with steering angle and rate limits (OSQP)"),
    ControllerSpec("mpc-offset-free", OffsetFreeMPCGains, build_offset_free_mpc, True,
                   "MPC with a steering-bias state estimated by a Kalman filter"),
)
CONTROLLERS: Mapping[str, ControllerSpec] = MappingProxyType({s.kind: s for s in _SPECS})
"""Every controller kind, in documentation order."""


def gain_keys() -> frozenset[str]:
    """Every gain key of every kind (a ``[controller]`` table may hold any of them)."""
    return frozenset(k for s in _SPECS for k in s.gain_keys)


def markdown_table() -> str:
    """The table of kinds and gain keys in ``docs/scenarios.md`` (tested to match)."""
    lines = ["| kind | gain keys | needs a planned path | what it is |", "|---|---|---|---|"]
    for s in _SPECS:
        keys = ", ".join(f"`{k}`" for k in s.gain_keys) or "-"
        lines.append(f"| `{s.kind}` | {keys} | {'yes' if s.needs_path else 'no'} | "
                     f"{s.summary} |")
    return "\n".join(lines) + "\n"
