"""Bad [[faults]] input: one error naming the key; the CLI exits 2 and writes nothing."""

from __future__ import annotations

import tomllib
from pathlib import Path
from typing import Any

import pytest
from fault_helpers import scenario

from ohmdrive.cli import main
from ohmdrive.errors import ScenarioError
from ohmdrive.scenario import apply_overrides, parse_scenario

ROOT = Path(__file__).resolve().parents[2]

CASES: dict[str, tuple[dict[str, Any], str, str]] = {
    "unknown-kind": ({"kind": "actuator-melted", "t": 1.0}, "faults[0].kind", "must be one of"),
    "end-before-onset": ({"kind": "actuator", "t": 1.0, "t_end": 0.5, "p": 0.5},
                         "faults[0].t_end", "after the onset"),
    "end-at-onset": ({"kind": "sensor-stuck", "t": 1.0, "t_end": 1.0, "signal": "y"},
                     "faults[0].t_end", "after the onset"),
    "onset-after-run": ({"kind": "actuator", "t": 2.0, "p": 0.5}, "faults[0].t",
                        "not before the end of the run"),
    "negative-onset": ({"kind": "actuator", "t": -1.0}, "faults[0].t", ">= 0"),
    "negative-duty": ({"kind": "actuator-intermittent", "t": 0.0, "period": 0.5,
                       "duty": -0.1}, "faults[0].duty", "[0, 1]"),
    "duty-above-1": ({"kind": "actuator-intermittent", "t": 0.0, "period": 0.5,
                      "duty": 1.5}, "faults[0].duty", "[0, 1]"),
    "zero-period": ({"kind": "actuator-intermittent", "t": 0.0, "period": 0.0, "duty": 0.5},
                    "faults[0].period", "> 0"),
    "unmeasured-signal": ({"kind": "sensor-bias", "t": 0.0, "signal": "vy", "value": 0.1},
                          "faults[0].signal", "not a measured signal"),
    "key-of-another-kind": ({"kind": "actuator", "t": 0.5, "rate": 0.1}, "faults[0].rate",
                            "unknown key for kind 'actuator'"),
    "missing-rate": ({"kind": "actuator-drift", "t": 0.5}, "faults[0].rate", "is required"),
    "missing-signal": ({"kind": "sensor-stuck", "t": 0.5}, "faults[0].signal", "is required"),
    "p-out-of-range": ({"kind": "actuator", "t": 0.5, "p": 1.5}, "faults[0].p", "(0, 1]"),
}


@pytest.mark.parametrize("case", sorted(CASES))
def test_bad_fault_names_its_key(case: str) -> None:
    fault, key, words = CASES[case]
    with pytest.raises(ScenarioError) as info:
        parse_scenario(scenario([fault]))
    assert info.value.key == key and words in info.value.message


def test_sensor_fault_on_an_open_loop_run_is_refused() -> None:
    data = {"name": "o", "vehicle": {"model": "bicycle"},
            "reference": {"kind": "step-steer", "steer": 0.01},
            "simulation": {"duration": 1.0, "dt": 1e-3},
            "faults": [{"kind": "sensor-bias", "t": 0.1, "signal": "r", "value": 0.1}]}
    with pytest.raises(ScenarioError, match="not measured") as info:
        parse_scenario(data)
    assert info.value.key == "faults[0].signal"


def test_faults_must_be_an_array_of_tables() -> None:
    with pytest.raises(ScenarioError) as info:
        parse_scenario({**scenario([]), "faults": {"kind": "actuator"}})
    assert info.value.key == "faults"


def test_second_fault_is_named_by_its_index() -> None:
    with pytest.raises(ScenarioError) as info:
        parse_scenario(scenario([{"kind": "actuator", "t": 0.1},
                                 {"kind": "actuator-drift", "t": 0.1, "rate": "fast"}]))
    assert info.value.key == "faults[1].rate"


def test_override_of_an_array_element() -> None:
    data = apply_overrides(scenario([{"kind": "actuator-drift", "t": 0.1, "rate": 0.1}]),
                           {"faults[0].rate": 0.3})
    assert parse_scenario(data).faults[0].rate == 0.3  # type: ignore[attr-defined]
    with pytest.raises(ScenarioError, match="1 element") as info:
        apply_overrides(data, {"faults[1].rate": 0.3})
    assert info.value.key == "faults[1]"


def test_cli_exits_2_with_one_line_and_writes_nothing(tmp_path: Path,
                                                      capsys: pytest.CaptureFixture[str]
                                                      ) -> None:
    text = (ROOT / "scenarios" / "paper-sine-fault.toml").read_text()
    text += '\n[[faults]]\nkind = "actuator-intermittent"\nt = 1.0\nperiod = 0.5\nduty = -0.2\n'
    tomllib.loads(text)
    path = tmp_path / "bad.toml"
    path.write_text(text)
    out = tmp_path / "out"
    assert main(["simulate", str(path), "--out", str(out)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert err == [f"ohmdrive: error: {path}: faults[0].duty: must be in [0, 1], got -0.2"]
    assert not out.exists()


def test_sweep_axis_on_a_key_the_kind_does_not_have(tmp_path: Path,
                                                    capsys: pytest.CaptureFixture[str]
                                                    ) -> None:
    base = (ROOT / "scenarios" / "paper-sine-fault.toml").read_text()
    base += '\n[[faults]]\nkind = "actuator"\nt = 5.0\n'
    (tmp_path / "base.toml").write_text(base)
    sweep = tmp_path / "s.toml"
    sweep.write_text('[sweep]\nname = "s"\nbase = "base.toml"\n'
                     '[axes]\n"faults[0].rate" = {values = [0.1, 0.2]}\n')
    out = tmp_path / "out"
    assert main(["sweep", str(sweep), "--out", str(out)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith(f"ohmdrive: error: {sweep}: axes.faults[0].rate: ")
    assert "unknown key for kind 'actuator'" in err[0]
    assert not out.exists()


def test_sweep_draws_a_fault_kinds_key_through_the_batch_runner(tmp_path: Path) -> None:
    import pandas as pd

    base = (ROOT / "scenarios" / "paper-sine-fault.toml").read_text().replace(
        "duration = 20.0", "duration = 3.0").replace("t = 3.0", "t = 1.0")
    base += '\n[[faults]]\nkind = "actuator-drift"\nt = 0.5\nrate = 0.0\n'
    (tmp_path / "base.toml").write_text(base)
    sweep = tmp_path / "s.toml"
    sweep.write_text('[sweep]\nname = "s"\nbase = "base.toml"\nsamples = 2\n'
                     'controllers = ["backstepping"]\n[axes]\n'
                     '"faults[0].rate" = {values = [0.0, 0.2]}\n'
                     '"faults[0].t" = {min = 0.5, max = 1.0, random = "uniform"}\n')
    out = tmp_path / "out"
    assert main(["sweep", str(sweep), "--out", str(out)]) == 0
    df = pd.read_parquet(out / "results.parquet")
    assert list(df["faults[0].rate"]) == [0.0, 0.0, 0.2, 0.2]
    # a faster drift leaves a larger error
    assert df["max_error"].iloc[2] > df["max_error"].iloc[0]
