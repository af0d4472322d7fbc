"""`ohmdrive compare`: the case matrix and one run of it (the whole study is a benchmark)."""

from __future__ import annotations

import pytest

from ohmdrive.cli import main
from ohmdrive.compare import COMPARED, FAULTS, PLANTS, SPEEDS, Case, cases, markdown, run_case


def test_the_matrix_covers_every_combination_once() -> None:
    matrix = [c for c in cases() if c.study == "matrix"]
    assert len(matrix) == len(COMPARED) * len(FAULTS) * len(PLANTS) * len(SPEEDS) == 160
    assert len({(c.controller, c.fault, c.plant, c.vx) for c in matrix}) == 160
    assert set(COMPARED) >= {"mpc", "mpc-offset-free", "lqi", "smc-integral"}
    both = [c for c in matrix if c.fault == "both"]
    assert {(c.p, c.d) for c in both} == {(0.5, 0.03)}


def test_one_case_measures_what_the_table_reports() -> None:
    row = run_case(Case("matrix", "lqr", "bias", "linear", 10.0, 1.0, 0.03))
    assert row["max_error"] >= row["max_error_after_fault"] > 0.0
    assert row["rms_error"] <= row["max_error"]
    assert row["peak_steer_rate"] <= 0.4 + 1e-9  # the actuator's rate limit
    assert row["left_lane"] is (row["max_error"] > 1.0)
    table = markdown([row])
    assert "| linear | 10 | bias | lqr |" in table
    assert row["mpc_slack_steps"] == row["mpc_fallbacks"] == 0 and table.endswith("| - |\n")


def test_compare_refuses_zero_workers(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["compare", "--workers", "0", "--out", "/nonexistent/x"]) == 2
    assert "--workers: must be >= 1" in capsys.readouterr().err
