"""``controller.law = "printed"``: eqs. (15)-(18) of the paper exactly as printed (issue 9,
item 3), against the corrected laws on paper-sine-fault (docs/paper-errata.md).

Reference numbers of an independent reproduction: at the paper's gains both give about
0.0104 m RMS after the fault; with r1 = 1e-3 the printed laws diverge (about 37 m, estimates
to about 1e6) while the corrected laws give about 0.0044 m.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from ohmdrive.cli import main
from ohmdrive.control.ftc import ftc_law, printed_law
from ohmdrive.errors import ScenarioError
from ohmdrive.metrics import compute_metrics
from ohmdrive.report import scenario_path
from ohmdrive.scenario import build_closed_loop, load_scenario
from ohmdrive.sim import simulate
from ohmdrive.sim.batch import simulate_batch
from sim_cache import run


def _estimates_peak(name: str, **overrides: object) -> float:
    res = run(name, **overrides).result
    return float(max(np.nanmax(np.abs(res["theta_hat"])), np.nanmax(np.abs(res["h_hat"])),
                     np.nanmax(res["w_norm"])))


def test_at_the_paper_gains_printed_and_corrected_agree() -> None:
    corrected = run("paper-sine-fault", controller__kind="rbf-ftc").metrics
    printed = run("paper-sine-fault", controller__law="printed").metrics
    # measured: corrected 0.010429 m, printed 0.010435 m
    assert corrected["rms_error_after_fault"] == pytest.approx(0.0104, rel=0.02)
    assert printed["rms_error_after_fault"] == pytest.approx(0.0104, rel=0.02)
    assert printed["rms_error_after_fault"] == pytest.approx(
        corrected["rms_error_after_fault"], rel=1e-3)


def test_with_faster_theta_adaptation_the_printed_laws_diverge() -> None:
    printed = run("paper-sine-fault", controller__law="printed", controller__r1=1e-3)
    corrected = run("paper-sine-fault", controller__r1=1e-3)
    # measured: the printed run passes the 50 m divergence bound at t = 12.78 s with an RMS
    # of 30.5 m over the samples before (the reference, which runs on, gives ~37 m); its
    # estimates reach 7.7e5 (reference ~1e6); theta^ crosses zero (no projection). The
    # instant of the blow-up is not a property of the laws but of rounding: the same RBF
    # layer evaluated three ways that agree to 1e-15 gives 11.2, 12.8 and 15.5 s
    # (benchmarks/printed_law_rounding.py, docs/paper-errata.md), so the test asserts only
    # that it blows up after the fault.
    assert printed.metrics["diverged"] is True
    assert 3.0 < printed.metrics["diverged_at"] < 20.0
    assert printed.metrics["rms_error_after_fault"] > 20.0
    assert _estimates_peak("paper-sine-fault", controller__law="printed",
                           controller__r1=1e-3) > 1e5
    assert np.nanmin(printed.result["theta_hat"]) < 0
    # measured 0.00416 m (reference ~0.0044 m): the corrected laws hold the lane
    assert corrected.metrics["diverged"] is False
    assert corrected.metrics["rms_error_after_fault"] == pytest.approx(0.0042, rel=0.05)
    assert _estimates_peak("paper-sine-fault", controller__r1=1e-3) < 200


@pytest.mark.parametrize("e1,e2,w_dot_h,h_hat,theta", [(0.3, -0.2, 1.5, 4.0, 60.0),
                                                       (-1.0, 0.5, -2.0, 0.0, 5.0)])
def test_printed_law_is_eqs_15_to_18_as_printed(e1: float, e2: float, w_dot_h: float,
                                                h_hat: float, theta: float) -> None:
    nu_printed, r1, r2, r3 = 2.0, 1e-2, 2e-3, 5e-3
    v, d_theta, d_h, c = printed_law(nu_printed, e2, w_dot_h, h_hat, theta, r1, r2)
    assert v == pytest.approx((nu_printed - w_dot_h - h_hat) / theta)  # eq. (18)
    assert (d_theta, d_h, c) == pytest.approx((e2 * v / r1, e2 / r2, e2 / r2))  # (15)-(17)
    # the corrected law: the -e1 term in v, 1/r3 in eq. (17)
    vc, _, dhc, cc = ftc_law(nu_printed - e1, e2, w_dot_h, h_hat, theta, 1.0, 100.0, r1, r2, r3)
    assert vc - v == pytest.approx(-e1 / theta)
    assert (dhc, cc) == pytest.approx((e2 / r2, e2 / r3))


def test_printed_law_has_no_projection() -> None:
    # theta^ below theta_min: the corrected law uses theta_min, the printed one theta^ itself
    v, d_theta, _, _ = printed_law(1.0, -1.0, 0.0, 0.0, 0.5, 1.0, 1.0)
    vc, d_theta_c, _, _ = ftc_law(1.0, -1.0, 0.0, 0.0, 0.5, 10.0, 100.0, 1.0, 1.0, 1.0)
    assert v == pytest.approx(2.0) and vc == pytest.approx(0.1)
    assert d_theta == pytest.approx(-2.0) and d_theta_c == 0.0


def _write(tmp_path: Path, edit: str) -> Path:
    text = scenario_path("paper-sine-fault").read_text().replace("k1 = 5.0", f"k1 = 5.0\n{edit}")
    p = tmp_path / "law.toml"
    p.write_text(text)
    return p


def test_unknown_law_is_one_line_naming_the_key(tmp_path: Path,
                                                capsys: pytest.CaptureFixture[str]) -> None:
    path = _write(tmp_path, 'law = "paper"')
    out = tmp_path / "o"
    assert main(["simulate", str(path), "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert err == (f"ohmdrive: error: {path}: controller.law: must be one of 'corrected', "
                   "'printed', got 'paper'\n")
    assert not out.exists()


def test_printed_laws_with_antiwindup_are_refused(tmp_path: Path) -> None:
    with pytest.raises(ScenarioError) as info:
        load_scenario(_write(tmp_path, 'law = "printed"\nantiwindup = "sigma"'))
    assert info.value.key == "controller.antiwindup"


def test_the_batch_runner_runs_the_printed_laws_as_simulate_does() -> None:
    s = load_scenario(scenario_path("paper-sine-fault"), {"controller.law": "printed",
                                                          "simulation.duration": 4.0})
    single = compute_metrics(simulate(build_closed_loop(s), s.duration, s.dt), s.settle_time)
    batch = simulate_batch([s], threads=1)
    for name in ("rms_error", "rms_error_after_fault", "peak_steer_cmd"):
        assert batch.metrics[name][0] == pytest.approx(single[name], rel=1e-9)
