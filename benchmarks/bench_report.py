"""Speed and size of the reports and animations (issue 14).

    python benchmarks/bench_report.py                 # reproduce, GIF, report sizes
    python benchmarks/bench_report.py --sweep10k      # also the 10,000-scenario sweep report

Measures, warm (a first run compiles and caches the kernels and is not counted):

- ``ohmdrive reproduce`` wall time, report and animations included (target <= 12 s), as a
  subprocess, ``--repeat`` times; and the part of it spent on the HTML report and the two
  animations (timed in-process on the same runs);
- a GIF of a 10 s drive at 20 frames/s (``ohmdrive animate`` on a ``simulate`` folder of
  ``lane-change-fault``), in-process and as a subprocess (with the imports), target <= 10 s;
- the sizes of ``report.html`` of reproduce, simulate, a reduced compare and, with
  ``--sweep10k``, of ``sweeps/fault-pdt.toml`` (10,000 scenarios x 2 controllers,
  target < 20 MB).

The machine's load average is printed: other processes on the 2 cores slow every figure.
"""

from __future__ import annotations

import argparse
import contextlib
import io
import os
import resource
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
OHMDRIVE = [sys.executable, "-m", "ohmdrive.cli"]


CPU: list[float] = []  # CPU seconds (user + sys, the command and its workers) of each _run


def _run(args: list[str]) -> float:
    """Wall time of one command; its CPU time is appended to CPU."""
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    t0 = time.perf_counter()
    subprocess.run([*OHMDRIVE, *args], check=True, stdout=subprocess.DEVNULL)
    wall = time.perf_counter() - t0
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    CPU.append(after.ru_utime - before.ru_utime + after.ru_stime - before.ru_stime)
    return wall


def _mb(path: Path) -> str:
    return f"{path.stat().st_size / 1e6:.2f} MB"


def bench_reproduce(tmp: Path, repeat: int) -> None:
    out = tmp / "reproduce"
    _run(["reproduce", "--out", str(out), "--quiet"])  # warm-up: kernels cached
    times = [_run(["reproduce", "--out", str(out), "--quiet"]) for _ in range(repeat)]
    cpu = statistics.median(CPU[-repeat:])
    print(f"reproduce (report + 2 animations), warm, {repeat} runs: median "
          f"{statistics.median(times):.2f} s, min {min(times):.2f} s, max {max(times):.2f} s; "
          f"CPU (command + workers) median {cpu:.1f} s, i.e. >= {cpu / 2:.1f} s on 2 idle cores")
    print(f"  report.html {_mb(out / 'report.html')}; "
          + ", ".join(f"{p.name} {_mb(p)}" for p in sorted(out.glob("anim_*.gif"))))
    # the HTML and animation share, in-process on the same runs
    from ohmdrive.plots.animation import encode
    from ohmdrive.report import ANIMATED, CONTROLLERS, REPRODUCED, run_scenario, scenario_path
    from ohmdrive.scenario import load_scenario
    from ohmdrive.webreport import drive_animation
    from ohmdrive.webreport.reports import reproduce_report

    runs = {n: {c: run_scenario(load_scenario(scenario_path(n), {"controller.kind": c}))
                for c in CONTROLLERS} for n in REPRODUCED}
    metrics = {"scenarios": {n: {c: r.metrics for c, r in per.items()}
                             for n, per in runs.items()}}
    t0 = time.perf_counter()
    anims = {n: encode(drive_animation(runs[n]["rbf-ftc"])) for n in ANIMATED}
    t1 = time.perf_counter()
    texts = {n: scenario_path(n).read_text() for n in runs}
    reproduce_report(runs, metrics, texts, "bench", anims)
    t2 = time.perf_counter()
    print(f"  of which (in-process, one core): 2 animations rendered and encoded {t1 - t0:.2f} s, "
          f"report.html built {t2 - t1:.2f} s")


def bench_against(rev: str, tmp: Path, repeat: int) -> None:
    """``reproduce`` of this tree and of git revision ``rev`` (its src/), interleaved."""
    base = tmp / "base"
    base.mkdir()
    archive = subprocess.run(["git", "-C", str(ROOT), "archive", rev, "src"], check=True,
                             capture_output=True).stdout
    subprocess.run(["tar", "-x", "-C", str(base)], input=archive, check=True)
    trees = {"this tree": ROOT / "src", rev: base / "src"}
    results: dict[str, list[tuple[float, float]]] = {k: [] for k in trees}
    for _ in range(repeat + 1):  # the first round warms (compiles) both and is dropped
        for name, src in trees.items():
            env = dict(os.environ, PYTHONPATH=str(src))
            before = resource.getrusage(resource.RUSAGE_CHILDREN)
            t0 = time.perf_counter()
            # no --quiet: older trees lack it; off a TTY no bar is drawn either way
            subprocess.run([sys.executable, "-m", "ohmdrive.cli", "reproduce", "--out",
                            str(tmp / name.replace(" ", "-"))], env=env,
                           check=True, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
            wall = time.perf_counter() - t0
            after = resource.getrusage(resource.RUSAGE_CHILDREN)
            results[name].append((wall, after.ru_utime - before.ru_utime
                                  + after.ru_stime - before.ru_stime))
    for name, rows in results.items():
        walls = [w for w, _ in rows[1:]]
        cpus = [c for _, c in rows[1:]]
        print(f"reproduce, {name}: wall median {statistics.median(walls):.2f} s "
              f"(min {min(walls):.2f}), CPU median {statistics.median(cpus):.1f} s")


def bench_gif(tmp: Path, repeat: int) -> None:
    run = tmp / "lc"
    _run(["simulate", str(ROOT / "scenarios" / "lane-change-fault.toml"), "--out", str(run),
          "--quiet"])
    print(f"simulate lane-change-fault: report.html {_mb(run / 'report.html')}")
    from ohmdrive.cli import main

    gif = tmp / "drive.gif"
    argv = ["animate", str(run), "--out", str(gif), "--quiet"]
    with contextlib.redirect_stdout(io.StringIO()):
        main(argv)  # warm-up
        inproc = []
        for _ in range(repeat):
            t0 = time.perf_counter()
            main(argv)
            inproc.append(time.perf_counter() - t0)
    sub = [_run(["animate", str(run), "--out", str(gif), "--quiet"]) for _ in range(repeat)]
    print(f"GIF of a 10 s drive at 20 frames/s (201 frames, {_mb(gif)}): in-process median "
          f"{statistics.median(inproc):.2f} s; command (with imports) median "
          f"{statistics.median(sub):.2f} s, CPU {statistics.median(CPU[-repeat:]):.2f} s")
    mp4 = tmp / "drive.mp4"
    t = _run(["animate", str(run), "--out", str(mp4), "--quiet"])
    print(f"MP4 of the same drive: command {t:.2f} s, {_mb(mp4)}")


def bench_compare(tmp: Path) -> None:
    sys.path.insert(0, str(ROOT / "tests"))
    from ohmdrive.compare import compare
    from report_outputs import reduced_cases

    out = tmp / "compare"
    todo = reduced_cases()
    t0 = time.perf_counter()
    compare(out, 2, None, "bench", todo)
    print(f"compare, reduced ({len(todo)} cases): {time.perf_counter() - t0:.1f} s, "
          f"report.html {_mb(out / 'report.html')}")


def bench_sweep10k(out: Path) -> None:
    t0 = time.perf_counter()
    _run(["sweep", str(ROOT / "sweeps" / "fault-pdt.toml"), "--out", str(out), "--quiet"])
    total = time.perf_counter() - t0
    import pandas as pd

    rows = len(pd.read_parquet(out / "results.parquet"))
    print(f"sweep fault-pdt ({rows} runs): {total:.1f} s in all; report.html "
          f"{_mb(out / 'report.html')} (target < 20 MB)")
    from ohmdrive.sweep.runner import summary
    from ohmdrive.sweep.spec import load_sweep
    from ohmdrive.webreport import write_sweep_report

    spec = load_sweep(ROOT / "sweeps" / "fault-pdt.toml")
    t0 = time.perf_counter()
    write_sweep_report(out, out / "results.parquet", spec,
                       summary(out / "results.parquet", spec.controllers), "bench")
    print(f"  the sweep report alone: {time.perf_counter() - t0:.2f} s")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=3)
    parser.add_argument("--sweep10k", action="store_true",
                        help="also run sweeps/fault-pdt.toml (about 2 minutes)")
    parser.add_argument("--sweep-dir", type=Path, default=None,
                        help="folder of the 10,000-run sweep (kept; a rerun resumes it)")
    parser.add_argument("--only-sweep", action="store_true", help="only the sweep part")
    parser.add_argument("--against", metavar="REV", default=None,
                        help="only: reproduce of this tree against git revision REV, "
                             "interleaved (e.g. bfefce5, before the reports)")
    args = parser.parse_args()
    print(f"load average before: {os.getloadavg()[0]:.2f} (2 cores)")
    with tempfile.TemporaryDirectory() as d:
        tmp = Path(d)
        if args.against:
            bench_against(args.against, tmp, args.repeat)
        elif not args.only_sweep:
            bench_reproduce(tmp, args.repeat)
            bench_gif(tmp, args.repeat)
            bench_compare(tmp)
        if (args.sweep10k or args.only_sweep) and not args.against:
            bench_sweep10k(args.sweep_dir or tmp / "pdt")
    print(f"load average after: {os.getloadavg()[0]:.2f}")


if __name__ == "__main__":
    main()
