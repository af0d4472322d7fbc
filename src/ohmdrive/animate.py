"""``ohmdrive animate RUN_DIR --out FILE.gif|FILE.mp4``: the subcommand.

A layer above the core (it imports :mod:`ohmdrive.plots`). It reads a folder written by
``ohmdrive simulate`` (:mod:`ohmdrive.rundir`) and writes the top-down animation of
:mod:`ohmdrive.plots.animation`.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import Any

from ohmdrive.errors import ScenarioError
from ohmdrive.plots.animation import DEFAULT_FPS, FORMATS, MAX_FRAMES


def cmd_animate(args: argparse.Namespace) -> int:
    """Animate a run folder; write the GIF or MP4.

    Parameters
    ----------
    args
        ``run_dir``, ``out``, ``fps``, ``max_frames``, ``quiet``.

    Returns
    -------
    int
        Exit status 0 (errors are raised as :class:`~ohmdrive.errors.OhmdriveError`).
    """
    from ohmdrive.plots.animation import (
        check_fps,
        check_target,
        frame_times,
        render,
        scene_from_signals,
        write_animation,
    )
    from ohmdrive.progress import ProgressBars
    from ohmdrive.rundir import load_run

    fps = check_fps(args.fps)
    target = check_target(args.out)
    run = load_run(args.run_dir)
    signals = {c: run.trace[c].to_numpy() for c in run.trace.columns}
    scene = scene_from_signals(signals, run.scenario)
    if args.max_frames < 2:
        raise ScenarioError(f"must be >= 2, got {args.max_frames}", key="--max-frames")
    times, note = frame_times(float(scene.t[-1] - scene.t[0]), fps, args.max_frames)
    if note is not None:
        print(f"ohmdrive: note: {note}", file=sys.stderr)
    with ProgressBars("animate", "frame", quiet=args.quiet) as bars:
        anim = render(scene, fps, max_frames=args.max_frames, progress=bars(len(times)))
    write_animation(anim, target)
    print(f"wrote {target} ({len(anim.frames)} frames at {fps:g} frames/s)")
    return 0


def add_animate_parser(sub: Any) -> None:
    """Register ``ohmdrive animate`` on the CLI's subparsers.

    Parameters
    ----------
    sub
        The subparsers of the ``ohmdrive`` parser.
    """
    p = sub.add_parser("animate", help="animate a simulated run (GIF or MP4)",
                       description="Top-down view that follows the car: road and lane lines, "
                                   "obstacles where they are at each instant, the planned path, "
                                   "the car's footprint rotated by its heading, the steering "
                                   "angle and the active fault. Formats: "
                                   + "; ".join(f"{k}: {v}" for k, v in FORMATS.items())
                                   + f". At most {MAX_FRAMES} frames: a longer run is "
                                   "decimated (and says so).")
    p.add_argument("run_dir", type=Path, help="folder written by `ohmdrive simulate`")
    p.add_argument("--out", type=Path, required=True, help="FILE.gif or FILE.mp4")
    p.add_argument("--fps", type=float, default=DEFAULT_FPS,
                   help=f"frames per second of simulated time (default: {DEFAULT_FPS:g})")
    p.add_argument("--max-frames", type=int, default=MAX_FRAMES, metavar="N",
                   help=f"frame budget: a longer run is decimated to N frames and played "
                        f"faster, with a note (default: {MAX_FRAMES})")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.set_defaults(func=cmd_animate)
