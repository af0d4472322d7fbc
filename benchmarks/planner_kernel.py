"""The compiled planner kernel stage by stage, and against an earlier revision of itself.

``python benchmarks/planner_kernel.py stages [LENGTH ...]``
    Time per node of each stage of ``plan_kernel`` (docs/planner.md, per-stage table):
    an instrumented copy of the kernel returns early after a stage, and the difference of
    consecutive early returns is that stage's time. Lengths are interleaved in rounds.

``python benchmarks/planner_kernel.py ab REV [LENGTH ...]``
    The working tree's kernel against the kernel of git revision ``REV`` (for example
    ``HEAD``), interleaved in one process on the same inputs; asserts that both give bitwise
    the same plan, edge arrays and currents, then prints the time per node of each.

Both use the scaling layout of ``bench_planner.py`` (2 lanes, 21 offsets, an obstacle every
120 m) with the inputs ``plan()`` passes to the kernel; default lengths 100 m, 1 km, 10 km.
The copies are compiled without numba's cache (~10 s each).
"""

from __future__ import annotations

import importlib.util
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from types import ModuleType
from typing import Any

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import numpy as np

import ohmdrive.planning._kernels as kernels
from bench_planner import EGO, scaling_case
from ohmdrive.planning import plan

KERNEL = Path(kernels.__file__)
REPO = KERNEL.parents[3]
#: (line the early return goes before, stage that ends there); the last stage ends at the
#: kernel's own return
STAGES = (
    ("    # --- potential, h = exp", "obstacle cuts, pruning sweeps"),
    ("    last_row = n_br\n", "potential, h, conductances"),
    ("        lb = np.empty((size, kd + 1))", "Schur set-up"),
    ("        # --- one pass: the voltages", "assembly + Cholesky + solves"),
)
LAST_STAGE = "voltages, walk, edge arrays"
_EARLY = (
    "{ind}if stop == {k}:\n"
    "{ind}    return (True, np.zeros(0, dtype=np.int64), 0.0, np.zeros(0, dtype=np.int32), "
    "np.zeros(0, dtype=np.int8), np.zeros(0), np.zeros(0))\n"
)


def _load(source: str, name: str, folder: str) -> ModuleType:
    path = Path(folder) / f"{name}.py"
    path.write_text(source.replace("cache=True", "cache=False"))
    spec = importlib.util.spec_from_file_location(name, path)
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def _inputs(lengths: list[float]) -> dict[float, tuple[Any, ...]]:
    """The arguments ``plan()`` passes to the kernel for each length."""
    captured: dict[str, tuple[Any, ...]] = {}
    original = kernels.plan_kernel

    def spy(*args: Any) -> Any:
        captured["args"] = args
        return original(*args)

    kernels.plan_kernel = spy
    try:
        out = {}
        for length in lengths:
            plan(*scaling_case(length), EGO)
            out[length] = captured["args"]
        return out
    finally:
        kernels.plan_kernel = original


def _nodes(args: tuple[Any, ...]) -> int:
    return int(args[0].size * args[2].size)


def _time(fn: Any, args: tuple[Any, ...], *extra: Any) -> float:
    reps = max(3, int(2e5 / _nodes(args)))
    t0 = time.perf_counter()
    for _ in range(reps):
        fn(*args, *extra)
    return (time.perf_counter() - t0) / reps


def stages(lengths: list[float], rounds: int = 7) -> None:
    source = KERNEL.read_text()
    head = "    by_current: bool,\n) -> tuple"
    assert source.count(head) == 1
    source = source.replace(head, "    by_current: bool,\n    stop: int = 99,\n) -> tuple")
    for k, (line, _) in enumerate(STAGES, start=1):
        assert source.count(line) == 1, f"stage marker not found: {line!r}"
        indent = line[: len(line) - len(line.lstrip())]
        source = source.replace(line, _EARLY.format(ind=indent, k=k) + line)
    inputs = _inputs(lengths)
    with tempfile.TemporaryDirectory() as folder:
        staged = _load(source, "staged_kernel", folder).plan_kernel
        stops = [*range(1, len(STAGES) + 1), 99]
        times: dict[tuple[float, int], list[float]] = {}
        for _ in range(rounds):
            for length in lengths:
                for stop in stops:
                    t = _time(staged, inputs[length], stop)
                    times.setdefault((length, stop), []).append(t)
    names = [name for _, name in STAGES] + [LAST_STAGE]
    print(f"{'stage [ns/node]':32s}" + "".join(f"{length:>10.0f}" for length in lengths))
    for i, (name, stop) in enumerate(zip(names, stops, strict=True)):
        row = []
        for length in lengths:
            t = float(np.median(times[(length, stop)]))
            if i:
                t -= float(np.median(times[(length, stops[i - 1])]))
            row.append(t / _nodes(inputs[length]) * 1e9)
        print(f"{name:32s}" + "".join(f"{v:10.1f}" for v in row))
    totals = [
        float(np.median(times[(length, 99)])) / _nodes(inputs[length]) * 1e9
        for length in lengths
    ]
    print(f"{'total':32s}" + "".join(f"{v:10.1f}" for v in totals))


def ab(rev: str, lengths: list[float], rounds: int = 7) -> None:
    old_source = subprocess.run(
        ["git", "show", f"{rev}:{KERNEL.relative_to(REPO).as_posix()}"],
        cwd=REPO,
        capture_output=True,
        text=True,
        check=True,
    ).stdout
    inputs = _inputs(lengths)
    with tempfile.TemporaryDirectory() as folder:
        old = _load(old_source, "old_kernel", folder).plan_kernel
        new = _load(KERNEL.read_text(), "new_kernel", folder).plan_kernel
        for length in lengths:
            a, b = old(*inputs[length]), new(*inputs[length])
            assert a[0] == b[0] and a[2] == b[2], length
            for x, y in zip(a[1:2] + a[3:], b[1:2] + b[3:], strict=True):
                assert x.dtype == y.dtype and np.array_equal(x, y), f"plans differ at {length} m"
        times: dict[tuple[str, float], list[float]] = {}
        for _ in range(rounds):
            for length in lengths:
                for label, fn in (("old", old), ("new", new)):
                    times.setdefault((label, length), []).append(_time(fn, inputs[length]))
    print(f"bitwise equal plans; {rev} vs working tree, ns/node (median of {rounds} rounds)")
    for length in lengths:
        n = _nodes(inputs[length])
        t_old = float(np.median(times[("old", length)])) / n * 1e9
        t_new = float(np.median(times[("new", length)])) / n * 1e9
        print(f"{length:10.0f} m  {rev} {t_old:7.1f}  now {t_new:7.1f}  ({t_new / t_old - 1:+.1%})")


def main() -> None:
    if len(sys.argv) < 2 or sys.argv[1] not in ("stages", "ab") or (
        sys.argv[1] == "ab" and len(sys.argv) < 3
    ):
        sys.exit(__doc__)
    if sys.argv[1] == "stages":
        stages([float(x) for x in sys.argv[2:]] or [100.0, 1000.0, 10_000.0])
    else:
        ab(sys.argv[2], [float(x) for x in sys.argv[3:]] or [100.0, 1000.0, 10_000.0])


if __name__ == "__main__":
    main()
