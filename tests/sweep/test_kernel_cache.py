"""The batch kernels' on-disk cache: one file per structure, named by what it compiles."""

from __future__ import annotations

import types
from pathlib import Path

import pytest

from ohmdrive.compiled import source_digest
from ohmdrive.control.base import error_values
from ohmdrive.control.ftc import rbf_ftc_law
from ohmdrive.report import scenario_path
from ohmdrive.scenario import load_scenario
from ohmdrive.sim import compose
from ohmdrive.sim.batch import _pack, simulate_batch


def _errors_plus_one(pos: float, vel: float, ref_pos: float, ref_vel: float, ref_acc: float,
                     k1: float, k2: float) -> tuple[float, float, float]:
    e1, e2, nu = error_values(pos, vel, ref_pos, ref_vel, ref_acc, k1, k2)
    return e1, e2, nu + 1.0


def test_a_changed_callee_changes_the_digest_of_the_same_source() -> None:
    law = rbf_ftc_law
    mutant = types.FunctionType(law.__code__, {**law.__globals__,
                                               "error_values": _errors_plus_one}, law.__name__)
    assert source_digest(law) == source_digest(law)
    assert source_digest(mutant) != source_digest(law)


def test_a_changed_column_constant_changes_the_digest_of_the_same_source() -> None:
    """Numba freezes the column indices a leaf reads (``C_K1`` ...) into its code: a layout
    change with the leaf's text unchanged must give another kernel file."""
    law = rbf_ftc_law
    moved = types.FunctionType(law.__code__, {**law.__globals__,
                                              "C_K1": law.__globals__["C_K1"] + 1},
                               law.__name__)
    assert source_digest(moved) != source_digest(law)


def test_the_template_digest_covers_the_layout_it_imports(
        monkeypatch: pytest.MonkeyPatch) -> None:
    from ohmdrive.sim import layout

    before = compose._template_constants()
    compose._template_constants.cache_clear()
    monkeypatch.setattr(layout, "O_RMS", layout.O_RMS + 100)
    try:
        assert compose._template_constants() != before
    finally:
        compose._template_constants.cache_clear()


def test_structures_get_their_own_files_and_numba_caches_them(
        tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv("OHMDRIVE_CACHE_DIR", str(tmp_path))
    short = {"simulation.duration": 0.01, "fault.t": 0.005, "simulation.settle_time": 0.0}
    s = load_scenario(scenario_path("paper-sine-fault"), short)
    bs = load_scenario(scenario_path("paper-sine-fault"),
                       {**short, "controller": {"kind": "backstepping"}})
    st, st_bs = _pack(s).structure, _pack(bs).structure
    d, d_bs = compose._digest(st), compose._digest(st_bs)
    assert d != d_bs
    compose._load.cache_clear()
    try:
        simulate_batch([bs], threads=1)  # compiles backstepping's kernel into tmp_path
    finally:
        compose._load.cache_clear()
    files = {p.name for p in tmp_path.glob("ohmdrive_kernel_*.py")}
    assert files == {f"ohmdrive_kernel_{d_bs}.py"}
    assert (tmp_path / f"ohmdrive_kernel_{d_bs}.py").read_text() == compose._TEMPLATE.read_text()
    assert any((tmp_path / "__pycache__").glob(f"ohmdrive_kernel_{d_bs}.run_group-*.nbi"))
