"""Bad input: one line on stderr naming file, key and problem; exit 2; no traceback; no files."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

from ohmdrive.cli import main
from ohmdrive.errors import ScenarioError
from ohmdrive.scenario import load_scenario

GOOD = (Path(__file__).resolve().parents[1] / "scenarios" / "paper-sine-fault.toml").read_text()


def _write(tmp_path: Path, text: str) -> Path:
    p = tmp_path / "bad.toml"
    p.write_text(text)
    return p


def _edit(old: str, new: str) -> str:
    assert old in GOOD
    return GOOD.replace(old, new)


CASES = {
    "malformed": ("name = \n[vehicle", None, "malformed TOML"),
    "unknown-key": (_edit("vx = 10.0", "vx = 10.0\nmass = 3.0"), "vehicle.mass", "unknown key"),
    "wrong-type": (_edit("vx = 10.0", 'vx = "fast"'), "vehicle.vx", "must be a number"),
    "p-above-1": (_edit("p = 0.7", "p = 1.5"), "fault.p", "(0, 1]"),
    "p-zero": (_edit("p = 0.7", "p = 0.0"), "fault.p", "(0, 1]"),
    "dt-zero": (_edit("dt = 1e-3", "dt = 0.0"), "simulation.dt", "> 0"),
    "dt-negative": (_edit("dt = 1e-3", "dt = -1e-3"), "simulation.dt", "> 0"),
    "duration-zero": (_edit("duration = 20.0", "duration = 0.0"), "simulation.duration", "> 0"),
    "duration-not-multiple": (_edit("duration = 20.0", "duration = 20.0005"),
                              "simulation.duration", "whole number of steps"),
    "nan": (_edit("d = 1.0", "d = nan"), "fault.d", "finite"),
    "inf": (_edit("amplitude = 4.0", "amplitude = inf"), "reference.amplitude", "finite"),
    "unknown-controller": (_edit('kind = "rbf-ftc"', 'kind = "pid"'), "controller.kind",
                           "must be one of"),
    "unknown-gain": (_edit("k1 = 5.0", "kk1 = 5.0"), "controller.kk1", "unknown key"),
    "unknown-preset": (_edit('preset = "dyna"', 'preset = "tesla"'), "vehicle.preset",
                       "unknown preset"),
    "negative-mass": (_edit("vx = 10.0", "vx = 10.0\nm = -1.0"), "vehicle.m", "> 0"),
    "fault-after-end": (_edit("t = 3.0", "t = 30.0"), "fault.t", "after the end"),
    "missing-name": (GOOD.replace('name = "paper-sine-fault"', ""), "name", "is required"),
}


@pytest.mark.parametrize("case", sorted(CASES))
def test_library_raises_scenario_error_with_file_and_key(tmp_path: Path, case: str) -> None:
    text, key, words = CASES[case]
    path = _write(tmp_path, text)
    with pytest.raises(ScenarioError) as info:
        load_scenario(path)
    assert info.value.file == str(path)
    assert info.value.key == key
    assert words in info.value.message


@pytest.mark.parametrize("case", sorted(CASES))
def test_cli_prints_one_line_and_exits_2(tmp_path: Path, case: str,
                                         capsys: pytest.CaptureFixture[str]) -> None:
    text, key, words = CASES[case]
    path = _write(tmp_path, text)
    out = tmp_path / "out"
    assert main(["simulate", str(path), "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "Traceback" not in err
    assert str(path) in err and words in err and (key is None or key in err)
    assert not out.exists()


def test_missing_scenario_file(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    missing = tmp_path / "nope.toml"
    assert main(["simulate", str(missing), "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err
    assert err.strip() == f"ohmdrive: error: {missing}: no such file"


def test_output_folder_that_is_a_file(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    blocker = tmp_path / "file"
    blocker.write_text("not a folder")
    assert main(["simulate", str(_write(tmp_path, GOOD)), "--out", str(blocker / "o")]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and str(blocker / "o") in err and "cannot write" in err
    assert main(["reproduce", "--out", str(blocker / "o")]) == 2


def test_bad_set_override(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["simulate", str(_write(tmp_path, GOOD)), "--out", str(tmp_path / "o"),
                 "--set", "fault.p=2"]) == 2
    assert "fault.p: must be in (0, 1]" in capsys.readouterr().err


def test_installed_command_has_no_traceback(tmp_path: Path) -> None:
    proc = subprocess.run([sys.executable, "-m", "ohmdrive.cli", "simulate",
                           str(_write(tmp_path, _edit("p = 0.7", "p = 1.5"))), "--out",
                           str(tmp_path / "o")], capture_output=True, text=True, check=False)
    assert proc.returncode == 2
    assert proc.stderr.splitlines() == [f"ohmdrive: error: {tmp_path / 'bad.toml'}: fault.p: "
                                        "must be in (0, 1], got 1.5"]


def test_unreachable_initial_state(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    # a 12 m/s lateral rate at t = 0 cannot be had at 10 m/s: an input error, not a crash
    # (start written: by default such a run starts at rest, tests/test_defaults.py)
    out = tmp_path / "o"
    assert main(["simulate", str(_write(tmp_path, GOOD)), "--out", str(out),
                 "--set", "vehicle.model=bicycle", "--set", "reference.amplitude=12",
                 "--set", "simulation.start=on-reference"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "simulation.start" in err
    assert not out.exists()


@pytest.mark.parametrize("sets,key", [
    (["simulation.duration=1e9"], "simulation.duration"),  # traces would not fit in memory
    (["reference.omega=1e6"], "reference.omega"),  # the step cannot resolve the sine
    (["sensors.delay=100", "sensors.seed=1"], "sensors.delay"),  # longer than the run
    (["sensors.seed=-1"], "sensors.seed"),
])
def test_runs_the_grid_cannot_hold(tmp_path: Path, capsys: pytest.CaptureFixture[str],
                                   sets: list[str], key: str) -> None:
    out = tmp_path / "o"
    args = ["simulate", str(_write(tmp_path, GOOD)), "--out", str(out)]
    for item in sets:
        args += ["--set", item]
    assert main(args) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and key in err and "Traceback" not in err
    assert not out.exists()


def test_a_diverging_run_is_flagged_not_hidden(tmp_path: Path,
                                               capsys: pytest.CaptureFixture[str]) -> None:
    # the paper's gains at 20 m/s on the paper model: the adaptive loop diverges
    out = tmp_path / "o"
    assert main(["simulate", str(_write(tmp_path, GOOD)), "--out", str(out),
                 "--set", "vehicle.vx=20"]) == 0
    assert "DIVERGED" in capsys.readouterr().out
    import json

    metrics = json.loads((out / "metrics.json").read_text())
    assert metrics["diverged"] is True and 0 < metrics["diverged_at"] < 20
    assert (out / "trace.csv").stat().st_mode & 0o777 == 0o644 & ~_umask()


def _umask() -> int:
    import os

    mask = os.umask(0)
    os.umask(mask)
    return mask
