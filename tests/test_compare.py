"""`ohmdrive compare`: the case matrix and one run of it (the whole study is a benchmark)."""

from __future__ import annotations

import math

import pytest

from ohmdrive.cli import main
from ohmdrive.compare import (
    COMPARED,
    FAULTS,
    PLANTS,
    SPEEDS,
    Case,
    batch_rows,
    cases,
    markdown,
    run_case,
)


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


# The cases compare runs through the batch runner give run_case's rows to 1e-9: a fault-free
# run (whose after-fault window still starts at 1.6 s) and a faulted one at 25 m/s.
BATCH_CASES = (Case("matrix", "lqr", "none", "linear", 10.0, 1.0, 0.0),
               Case("matrix", "rbf-ftc", "both", "nonlinear", 25.0, 0.5, 0.03))


def test_the_batch_runner_gives_the_rows_of_run_case() -> None:
    for case, row in zip(BATCH_CASES, batch_rows(BATCH_CASES, threads=1), strict=True):
        single = run_case(case)
        assert row.keys() == single.keys()
        for key, value in single.items():
            if isinstance(value, float) and math.isfinite(value):
                assert row[key] == pytest.approx(value, rel=1e-9, abs=1e-12), (case, key)
            else:
                assert row[key] == value, (case, key)
