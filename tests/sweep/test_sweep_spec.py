"""Sweep files: generated scenarios, and one-line errors with exit status 2 for bad input."""

from __future__ import annotations

import time
from pathlib import Path

import pytest
from sweep_helpers import BASE, SMALL

from ohmdrive.cli import main
from ohmdrive.errors import ScenarioError
from ohmdrive.sweep import load_sweep


def _write(tmp_path: Path, text: str, name: str = "s.toml") -> Path:
    p = tmp_path / name
    p.write_text(text)
    return p


def _spec(axes: str, extra: str = "") -> str:
    return (f'[sweep]\nname = "t"\nbase = "{BASE.as_posix()}"\n{extra}\n'
            f'[set]\n"simulation.duration" = 3.0\n"fault.t" = 1.0\n[axes]\n{axes}\n')


def test_grid_order_and_random_draws(small_spec: Path) -> None:
    spec = load_sweep(small_spec)
    assert spec.n_scenarios == 3 * 2 * 2
    assert spec.n_chunks == 4
    # first axis slowest, random draws innermost
    v = [spec.axis_values(i) for i in range(spec.n_scenarios)]
    assert [x["fault.p"] for x in v[:6]] == [0.5, 0.5, 0.5, 0.5, 0.75, 0.75]
    assert [x["fault.d"] for x in v[:4]] == [0.0, 0.0, 0.4, 0.4]
    assert v[0]["fault.t"] == v[2]["fault.t"] != v[1]["fault.t"]
    assert all(2.5 <= x["fault.t"] <= 2.9 for x in v)
    again = load_sweep(small_spec)
    assert [again.axis_values(i) for i in range(12)] == v  # seeded
    assert again.digest() == spec.digest()


def test_inline_base_and_example_sweeps_load() -> None:
    root = Path(__file__).resolve().parents[2] / "sweeps"
    big = load_sweep(root / "fault-pdt.toml")
    assert big.n_scenarios == 10_000 and big.controllers == ("backstepping", "rbf-ftc")
    small = load_sweep(root / "small-speed-gain.toml")
    assert small.n_scenarios == 3 * 8
    assert small.base_source.endswith("[base]")


BAD = [
    ('"fault.q" = {values = [0.5]}', "", "axes.fault.q", "unknown key"),
    ('"nothing.here" = {values = [1.0]}', "", "axes.nothing.here", "unknown key"),
    ('"fault.p" = {values = []}', "", "axes.fault.p.values", "non-empty"),
    ('"fault.p" = {min = 0.9, max = 0.5, num = 3}', "", "axes.fault.p.min", "greater than max"),
    ('"fault.p" = {min = 0.5, max = 0.9, num = 0}', "", "axes.fault.p.num", ">= 1"),
    ('"fault.p" = {min = 0.5, max = 0.9, random = "uniform"}', "samples = 0", "sweep.samples",
     ">= 1"),
    ('"fault.p" = {min = 0.5, max = 0.9, random = "uniform"}', "", "sweep.samples",
     "need sweep.samples"),
    ('"fault.p" = {min = 0.5, max = 1.5, num = 3}', "", "axes.fault.p", "(0, 1]"),
    ('"fault.p" = {values = [0.5]}', 'controllers = ["lqr-typo"]', "axes",
     "controller.kind: must be one of"),
    ('"fault.p" = {values = [0.5]}', 'controllers = ["rbf-ftc"]\n[tuning.lqr]\nmax_steer = 0.1',
     "tuning.lqr", "is not one of sweep.controllers"),
    ('"fault.p" = {values = [0.5]}', 'controllers = ["lqr"]\n[tuning.lqr]\nkind = "smc"',
     "tuning.lqr", "without kind"),
]


@pytest.mark.parametrize(("axes", "extra", "key", "text"), BAD)
def test_bad_sweep_is_one_line_exit_2(tmp_path: Path, capsys: pytest.CaptureFixture[str],
                                      axes: str, extra: str, key: str, text: str) -> None:
    path = _write(tmp_path, _spec(axes, extra))
    code = main(["sweep", str(path), "--out", str(tmp_path / "out"), "--quiet"])
    err = capsys.readouterr().err.strip()
    assert code == 2
    assert len(err.splitlines()) == 1
    assert err.startswith(f"ohmdrive: error: {path}: {key}: ")
    assert text in err
    assert not (tmp_path / "out" / "sweep.json").exists()


def test_library_raises_scenario_error(tmp_path: Path) -> None:
    path = _write(tmp_path, _spec('"fault.p" = {values = []}'))
    with pytest.raises(ScenarioError) as err:
        load_sweep(path)
    assert err.value.key == "axes.fault.p.values" and err.value.file == str(path)


def test_unreachable_scheduler_fails_fast(tmp_path: Path, capsys: pytest.CaptureFixture[str]
                                          ) -> None:
    pytest.importorskip("distributed")
    path = _write(tmp_path, SMALL.replace("chunk_size = 3", "chunk_size = 3\nsamples = 1"))
    t0 = time.perf_counter()
    code = main(["sweep", str(path), "--out", str(tmp_path / "o"), "--quiet",
                 "--scheduler", "tcp://127.0.0.1:9"])
    elapsed = time.perf_counter() - t0
    err = capsys.readouterr().err.strip()
    assert code == 2 and elapsed < 10.0
    assert len(err.splitlines()) == 1
    assert err.startswith("ohmdrive: error: --scheduler: cannot reach the Dask scheduler at "
                          "'tcp://127.0.0.1:9' within 5 s")


def test_folder_of_another_sweep_or_changed_spec_is_refused(
        tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    one = _write(tmp_path, _spec('"fault.p" = {values = [0.5]}'), "one.toml")
    out = tmp_path / "out"
    assert main(["sweep", str(one), "--out", str(out), "--quiet", "--no-plots"]) == 0
    capsys.readouterr()
    other = _write(tmp_path, _spec('"fault.p" = {values = [0.5]}').replace('"t"', '"u"'),
                   "two.toml")
    assert main(["sweep", str(other), "--out", str(out), "--quiet"]) == 2
    err = capsys.readouterr().err.strip()
    assert err == (f"ohmdrive: error: {out}: holds the results of another sweep ('t'); use "
                   "another --out folder")
    one.write_text(_spec('"fault.p" = {values = [0.6]}'))
    assert main(["sweep", str(one), "--out", str(out), "--quiet"]) == 2
    err = capsys.readouterr().err.strip()
    assert err == (f"ohmdrive: error: {out}: the sweep spec {one} changed since the partial "
                   "run in this folder: use another --out folder or delete this one")


def test_a_run_the_batch_runner_refuses_leaves_no_output(
        tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    # the second run starts (start = on-reference written) with a 12 m/s lateral rate at
    # 10 m/s: every run is checked before anything is written
    spec = (f'[sweep]\nname = "omega"\nbase = "{BASE.as_posix()}"\n'
            'controllers = ["rbf-ftc"]\n[set]\n"vehicle.model" = "bicycle"\n'
            '"simulation.start" = "on-reference"\n'
            '"simulation.duration" = 4.0\n[axes]\n"reference.omega" = {values = [1.0, 3.0]}\n')
    path = _write(tmp_path, spec)
    out = tmp_path / "out"
    assert main(["sweep", str(path), "--out", str(out), "--quiet"]) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith(f"ohmdrive: error: {path}: axes: scenario 1 (reference.omega=3.0")
    assert not out.exists()


def test_nan_in_the_base_is_an_error_even_under_an_axis(tmp_path: Path,
                                                        capsys: pytest.CaptureFixture[str]
                                                        ) -> None:
    spec = ('[sweep]\nname = "nan"\ncontrollers = ["rbf-ftc"]\n[base]\nname = "b"\n'
            '[base.vehicle]\nvx = nan\n[base.reference]\nkind = "sine"\namplitude = 4.0\n'
            'omega = 1.0\n[base.controller]\nkind = "rbf-ftc"\n[base.simulation]\n'
            'duration = 3.0\ndt = 1e-3\n[axes]\n"vehicle.vx" = {values = [10.0, 12.0]}\n')
    path = _write(tmp_path, spec)
    assert main(["sweep", str(path), "--out", str(tmp_path / "out"), "--quiet"]) == 2
    assert capsys.readouterr().err.strip() == (f"ohmdrive: error: {path}: base.vehicle.vx: "
                                               "must be finite, got nan")
    assert not (tmp_path / "out").exists()
