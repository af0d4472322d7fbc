"""The controller registry: schema, CLI and docs derive from it; bad gains of the new kinds
are one-line errors naming the key."""

from __future__ import annotations

from pathlib import Path

import pytest

from ohmdrive.cli import build_parser, main
from ohmdrive.control.registry import CONTROLLERS, gain_keys, markdown_table
from ohmdrive.errors import ScenarioError
from ohmdrive.report import scenario_path
from ohmdrive.scenario import CONTROLLER_KINDS, build_closed_loop, load_scenario

DOCS = Path(__file__).resolve().parents[1] / "docs" / "scenarios.md"
LANE = str(scenario_path("lane-change-nonlinear"))


def test_the_docs_table_is_the_registrys() -> None:
    assert markdown_table() in DOCS.read_text()


def test_schema_and_cli_choices_are_the_registrys_kinds() -> None:
    assert CONTROLLER_KINDS == tuple(CONTROLLERS)
    simulate = build_parser()._subparsers._group_actions[0].choices["simulate"]  # type: ignore[union-attr]
    choices = next(a.choices for a in simulate._actions if a.dest == "controller")
    assert tuple(choices) == tuple(CONTROLLERS)


@pytest.mark.parametrize("kind", [k for k, s in CONTROLLERS.items() if s.needs_path])
def test_every_path_controller_builds_on_the_lane_change(kind: str) -> None:
    loop = build_closed_loop(load_scenario(LANE, {"controller": {"kind": kind}}))
    assert loop.controller.kind == kind


@pytest.mark.parametrize("kind", [k for k, s in CONTROLLERS.items() if s.needs_path])
def test_a_path_controller_needs_a_lane_change(kind: str) -> None:
    with pytest.raises(ScenarioError, match="tracks a planned path") as info:
        load_scenario(scenario_path("paper-sine"), {"controller": {"kind": kind}})
    assert info.value.key == "controller.kind"


def test_a_table_may_hold_every_kinds_gains() -> None:
    table = {"kind": "mpc", "k1": 5.0, "max_integral": 0.05, "bias_noise": 1e-3, "lam": 5.0}
    assert {"horizon", "max_integral", "bias_noise", "lam"} <= gain_keys()
    assert load_scenario(LANE, {"controller": table}).controller == "mpc"


BAD_GAINS = {  # one per documented error (docs/control.md, MPC, LQI and integral SMC)
    "horizon-below-sample": ("mpc", "horizon", 0.01, "at least the sample time"),
    "horizon-too-long": ("mpc", "horizon", 20.0, "at most 500"),
    "sample-time-zero": ("mpc", "sample_time", 0.0, "> 0"),
    "max-iter-not-int": ("mpc", "max_iter", 1.5, "integer"),
    "max-iter-zero": ("mpc", "max_iter", 0, "> 0"),
    "lateral-error-negative": ("mpc", "max_lateral_error", -0.1, "> 0"),
    "slack-weight-zero": ("mpc-offset-free", "slack_weight", 0.0, "> 0"),
    "bias-noise-zero": ("mpc-offset-free", "bias_noise", 0.0, "> 0"),
    "position-noise-negative": ("mpc-offset-free", "position_noise", -1.0, "> 0"),
    "max-integral-zero": ("lqi", "max_integral", 0.0, "> 0"),
    "smc-integral-phi": ("smc-integral", "phi", 0.0, "> 0"),
}


@pytest.mark.parametrize("case", sorted(BAD_GAINS))
def test_a_bad_gain_is_one_line_naming_the_key(case: str, tmp_path: Path,
                                               capsys: pytest.CaptureFixture[str]) -> None:
    kind, key, value, words = BAD_GAINS[case]
    out = tmp_path / "o"
    assert main(["simulate", LANE, "--out", str(out), "--set", f"controller.kind='{kind}'",
                 "--set", f"controller.{key}={value}"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "Traceback" not in err
    assert f"{LANE}: controller.{key}: " in err and words in err
    assert not out.exists()
