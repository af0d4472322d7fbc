"""Top-down animation of a drive that follows the car (``ohmdrive animate``).

Each frame shows the road edges and lane lines, the obstacles where they are at that
instant (``x + vx t``), the planned path, the car's track so far, the car's footprint rotated
by its heading ``psi`` with its front wheels turned by the applied steering angle ``delta``, a
steering gauge and the active fault. Frames are drawn with Pillow (no Matplotlib: a frame
costs about a millisecond); a GIF needs nothing more, an MP4 needs ``imageio-ffmpeg``
(``pip install 'ohmdrive[video]'``).

World coordinates: ``x`` along the road, ``y`` to the left (the road's, see
:mod:`ohmdrive.planning.road`). The paper model has no station; its station is the
integral of ``vx``.
"""

from __future__ import annotations

import io
import math
import os
import tempfile
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

from ohmdrive.errors import OutputError, ScenarioError
from ohmdrive.outputs import write_bytes_atomic

if TYPE_CHECKING:
    from PIL import Image

    from ohmdrive.planning import Obstacle, Road
    from ohmdrive.planning import Path as PlannedPath
    from ohmdrive.scenario import Scenario

FloatArray = NDArray[np.float64]

#: Output formats by file suffix.
FORMATS = {".gif": "GIF (Pillow)", ".mp4": "MP4 (H.264 through imageio-ffmpeg)"}
#: Most frames one animation has; a longer run is decimated to this many (and says so).
MAX_FRAMES = 3000
DEFAULT_FPS = 20.0
SIZE = (640, 360)  # px; both multiples of 8 (H.264 macro blocks)
VIEW_BEHIND, VIEW_AHEAD = 15.0, 35.0  # m of road shown behind and ahead of the car
_HEADER = 64  # px of text above the road view
_COLORS = {"ground": (78, 122, 70), "asphalt": (92, 92, 96), "line": (240, 240, 240),
           "header": (24, 26, 32), "text": (235, 235, 235), "fault": (255, 96, 80),
           "ok": (140, 220, 140), "path": (255, 170, 40), "track": (90, 180, 255),
           "car": (40, 110, 230), "wheel": (15, 15, 15), "obstacle": (180, 40, 40),
           "gauge": (70, 70, 80), "grid": (100, 140, 95)}


@dataclass(frozen=True)
class DriveScene:
    """What an animation shows, sampled on the simulation grid.

    Attributes
    ----------
    t, x, y, psi, delta : ndarray
        Time [s], station [m], lateral position [m], heading [rad] and applied road-wheel
        angle [rad] of the car.
    p, d : ndarray
        Fault effectiveness and bias [rad] in force at each sample (1 and 0: no fault).
    length, width, lf : float
        Footprint [m] and distance from the tracked point to the front axle [m].
    steer_max : float
        Full scale of the steering gauge [rad].
    road : Road or None
        The road, when the scenario has one.
    obstacles : tuple of Obstacle
        The obstacles (positions at t = 0, speeds).
    path_x, path_y : ndarray or None
        The planned, smoothed path, when there is one.
    title : str
        Scenario and controller.
    """

    t: FloatArray
    x: FloatArray
    y: FloatArray
    psi: FloatArray
    delta: FloatArray
    p: FloatArray
    d: FloatArray
    length: float
    width: float
    lf: float
    steer_max: float
    road: Road | None
    obstacles: tuple[Obstacle, ...]
    path_x: FloatArray | None
    path_y: FloatArray | None
    title: str


def _column(signals: Mapping[str, Any], name: str, default: float) -> FloatArray:
    if name in signals:
        return np.asarray(signals[name], dtype=np.float64)
    return np.full(len(np.asarray(signals["t"])), default)


def station(signals: Mapping[str, Any], vx0: float = 10.0) -> FloatArray:
    """The car's station along the road [m]: ``X``, or the integral of ``vx`` (paper model).

    Parameters
    ----------
    signals
        ``t`` and ``X``, or ``t`` and ``vx``.
    vx0
        Speed [m/s] when there is no ``vx`` signal.

    Returns
    -------
    ndarray
        The station at every sample.
    """
    if "X" in signals:
        return np.asarray(signals["X"], dtype=np.float64)
    t = np.asarray(signals["t"], dtype=np.float64)
    vx = _column(signals, "vx", vx0)
    return np.concatenate([[0.0], np.cumsum(0.5 * (vx[1:] + vx[:-1]) * np.diff(t))])


def scene_from_signals(signals: Mapping[str, Any], scenario: Scenario,
                       path: PlannedPath | None = None) -> DriveScene:
    """Build the scene of one run from its signals (a SimulationResult or a trace table).

    Parameters
    ----------
    signals
        ``t``, ``y``, ``psi``, ``delta`` and, if present, ``X``, ``Y``, ``vx``, ``p``, ``d``.
    scenario
        The scenario simulated (footprint, road, obstacles).
    path
        The planned path; planned from the scenario when None and it has a road and a
        lane-change reference.

    Returns
    -------
    DriveScene
        The scene.
    """
    from ohmdrive.scenario import LaneChange, plan_scenario

    t = np.asarray(signals["t"], dtype=np.float64)
    x = station(signals, scenario.speed.speeds[0])
    y = np.asarray(signals["Y" if "X" in signals else "y"], dtype=np.float64)
    if path is None and scenario.planning is not None and isinstance(scenario.reference,
                                                                   LaneChange):
        path = plan_scenario(scenario)[1]
    pb = scenario.planning
    steer_max = scenario.limits.steer_max if scenario.limits is not None \
        else scenario.params.steer_max
    return DriveScene(
        t=t, x=x, y=y, psi=np.asarray(signals["psi"], dtype=np.float64),
        delta=np.asarray(signals["delta"], dtype=np.float64),
        p=_column(signals, "p", 1.0), d=_column(signals, "d", 0.0),
        length=scenario.params.length, width=scenario.params.width, lf=scenario.params.lf,
        steer_max=steer_max, road=pb.road if pb else None,
        obstacles=pb.obstacles if pb else (),
        path_x=None if path is None else np.asarray(path.x, dtype=np.float64),
        path_y=None if path is None else np.asarray(path.y, dtype=np.float64),
        title=f"{scenario.name} ({scenario.model} model, {scenario.controller})")


def check_fps(fps: float) -> float:
    """Return ``fps`` if it is a finite frame rate > 0 and at most 120, else raise.

    Parameters
    ----------
    fps
        Frames per second.

    Returns
    -------
    float
        ``fps``.
    """
    if not math.isfinite(fps) or not 0.0 < fps <= 120.0:
        raise ScenarioError(f"must be > 0 and <= 120 frames per second, got {fps!r}",
                            key="--fps")
    return float(fps)


def check_target(path: str | Path) -> Path:
    """Check an animation file name before any work: a known suffix, a writable folder.

    Parameters
    ----------
    path
        ``FILE.gif`` or ``FILE.mp4``.

    Returns
    -------
    Path
        ``path``.
    """
    target = Path(path)
    suffix = target.suffix.lower()
    if suffix not in FORMATS:
        raise ScenarioError(f"unknown animation format {target.suffix or '(none)'!r}: "
                            f"use {' or '.join(FORMATS)}", key="--out", file=str(target))
    if suffix == ".mp4":
        _ffmpeg()
    folder = target.parent if str(target.parent) else Path(".")
    if not folder.is_dir() or not os.access(folder, os.W_OK | os.X_OK):
        raise OutputError(f"cannot write here: {folder} is not a writable folder",
                          file=str(target))
    return target


def _ffmpeg() -> Any:
    try:
        import imageio_ffmpeg
    except ImportError:
        raise ScenarioError("MP4 needs imageio-ffmpeg: pip install 'ohmdrive[video]' (or "
                            "write a .gif)", key="--out") from None
    return imageio_ffmpeg


@dataclass(frozen=True)
class Animation:
    """Rendered frames and their timing.

    Attributes
    ----------
    frames : list of PIL.Image.Image
        RGB frames.
    times : ndarray
        Simulation time [s] of each frame.
    fps : float
        Playback rate [frames/s].
    note : str or None
        Why the frames are fewer than ``duration * fps`` (decimated), if they are.
    """

    frames: list[Image.Image]
    times: FloatArray
    fps: float
    note: str | None


def frame_times(t_end: float, fps: float, max_frames: int = MAX_FRAMES
                ) -> tuple[FloatArray, str | None]:
    """Frame instants from 0 to ``t_end`` at ``fps``, at most ``max_frames`` of them.

    Parameters
    ----------
    t_end
        Duration of the run [s].
    fps
        Requested frames per second of simulated time.
    max_frames
        Frame budget.

    Returns
    -------
    times : ndarray
        The instants [s].
    note : str or None
        A sentence saying the run was decimated (played faster), or None.
    """
    wanted = math.floor(t_end * fps + 1e-9) + 1
    if wanted <= max_frames:
        return np.arange(wanted) / fps, None
    times = np.linspace(0.0, t_end, max_frames)
    note = (f"{t_end:g} s at {fps:g} frames/s would be {wanted} frames, more than the "
            f"budget of {max_frames}: decimated to {max_frames} frames, one every "
            f"{times[1]:.3g} s, played {times[1] * fps:.3g}x faster")
    return times, note


class _Camera:
    """World [m] to pixel mapping of one frame, centred on the car."""

    def __init__(self, x_car: float, y_mid: float, size: tuple[int, int]) -> None:
        self.w, self.h = size
        self.scale = self.w / (VIEW_BEHIND + VIEW_AHEAD)
        self.x0 = x_car - VIEW_BEHIND
        self.y_mid = y_mid
        self.row_mid = _HEADER + 0.5 * (self.h - _HEADER)

    def px(self, x: FloatArray | float, y: FloatArray | float
           ) -> tuple[FloatArray, FloatArray]:
        return ((np.asarray(x) - self.x0) * self.scale,
                self.row_mid - (np.asarray(y) - self.y_mid) * self.scale)

    def points(self, x: FloatArray, y: FloatArray) -> list[tuple[float, float]]:
        u, v = self.px(x, y)
        return list(zip(u.tolist(), v.tolist(), strict=True))


def _box(cx: float, cy: float, length: float, width: float, angle: float
         ) -> tuple[FloatArray, FloatArray]:
    """Corners of a rectangle centred at (cx, cy), rotated by ``angle`` [rad]."""
    lx = np.array([0.5, 0.5, -0.5, -0.5]) * length
    ly = np.array([0.5, -0.5, -0.5, 0.5]) * width
    c, s = math.cos(angle), math.sin(angle)
    return cx + c * lx - s * ly, cy + s * lx + c * ly


class _Painter:
    """Draws frames of one scene; the static parts are computed once."""

    def __init__(self, scene: DriveScene, size: tuple[int, int]) -> None:
        from PIL import ImageFont

        self.scene = scene
        self.size = size
        self.font = ImageFont.load_default(size=15)
        self.small = ImageFont.load_default(size=12)
        road = scene.road
        self.y_mid = 0.5 * road.width if road is not None else float(np.mean(scene.y))
        self._headers: dict[str, Image.Image] = {}  # the static header, by fault line

    def _static_header(self, fault_line: str, color: tuple[int, int, int]) -> Image.Image:
        """Header with the title, the fault line and the gauge's label (drawn once each)."""
        if fault_line not in self._headers:
            from PIL import Image, ImageDraw

            w, _ = self.size
            img = Image.new("RGB", (w, _HEADER), _COLORS["header"])
            draw = ImageDraw.Draw(img)
            draw.text((8, 4), self.scene.title, fill=_COLORS["text"], font=self.font)
            draw.text((8, 44), fault_line, fill=color, font=self.font)
            draw.text((w - 170, 39), f"steer \u00b1{self.scene.steer_max:.2g} rad",
                      fill=_COLORS["text"], font=self.small)
            self._headers[fault_line] = img
        return self._headers[fault_line]

    def frame(self, k: int) -> Image.Image:
        from PIL import Image, ImageDraw

        s = self.scene
        img = Image.new("RGB", self.size, _COLORS["ground"])
        draw = ImageDraw.Draw(img)
        cam = _Camera(float(s.x[k]), self.y_mid, self.size)
        x_lo, x_hi = cam.x0 - 5.0, cam.x0 + VIEW_BEHIND + VIEW_AHEAD + 5.0
        self._road(draw, cam, x_lo, x_hi)
        t = float(s.t[k])
        for o in s.obstacles:
            ox = o.x + o.vx * t
            if x_lo - o.length < ox < x_hi + o.length:
                bx, by = _box(ox, o.y, o.length, o.width, 0.0)
                draw.polygon(cam.points(bx, by), fill=_COLORS["obstacle"], outline=(0, 0, 0))
        if s.path_x is not None and s.path_y is not None:
            keep = (s.path_x >= x_lo) & (s.path_x <= x_hi)
            if np.count_nonzero(keep) >= 2:
                draw.line(cam.points(s.path_x[keep], s.path_y[keep]), fill=_COLORS["path"],
                          width=2)
        start = int(np.searchsorted(s.x, x_lo))
        if k - start >= 1:
            step = max(1, (k - start) // 200)
            idx = np.r_[np.arange(start, k, step), k]
            draw.line(cam.points(s.x[idx], s.y[idx]), fill=_COLORS["track"], width=2)
        self._car(draw, cam, k)
        self._header(img, draw, k)
        return img

    def _road(self, draw: Any, cam: _Camera, x_lo: float, x_hi: float) -> None:
        road = self.scene.road
        w, h = self.size
        if road is None:  # no road in the scenario: a 10 m grid to see the motion
            for gx in np.arange(math.floor(x_lo / 10.0) * 10.0, x_hi, 10.0):
                u = float(cam.px(gx, 0.0)[0])
                draw.line([(u, _HEADER), (u, h)], fill=_COLORS["grid"], width=1)
            return
        _, top = cam.px(0.0, road.width)
        _, bottom = cam.px(0.0, 0.0)
        draw.rectangle([0, float(top), w, float(bottom)], fill=_COLORS["asphalt"])
        for yy in (float(top), float(bottom)):
            draw.line([(0, yy), (w, yy)], fill=_COLORS["line"], width=3)
        dash = 3.0  # m of paint, then 3 m of gap: the dashes move with the road
        first = math.floor(x_lo / (2 * dash)) * 2 * dash
        for ly in road.lane_lines():
            v = float(cam.px(0.0, float(ly))[1])
            for gx in np.arange(first, x_hi, 2 * dash):
                u0, u1 = cam.px(np.array([gx, gx + dash]), 0.0)[0]
                draw.line([(float(u0), v), (float(u1), v)], fill=_COLORS["line"], width=2)

    def _car(self, draw: Any, cam: _Camera, k: int) -> None:
        s = self.scene
        x, y, psi, delta = float(s.x[k]), float(s.y[k]), float(s.psi[k]), float(s.delta[k])
        bx, by = _box(x, y, s.length, s.width, psi)
        draw.polygon(cam.points(bx, by), fill=_COLORS["car"], outline=(255, 255, 255))
        c, sn = math.cos(psi), math.sin(psi)
        for side in (-1.0, 1.0):  # front wheels, turned by delta
            wx = x + c * s.lf - sn * side * 0.4 * s.width
            wy = y + sn * s.lf + c * side * 0.4 * s.width
            ex, ey = _box(wx, wy, 0.7, 0.25, psi + delta)
            draw.polygon(cam.points(ex, ey), fill=_COLORS["wheel"])

    def _header(self, img: Image.Image, draw: Any, k: int) -> None:
        s = self.scene
        w, _ = self.size
        p, d = float(s.p[k]), float(s.d[k])
        if p != 1.0 or d != 0.0:
            text, color = f"FAULT active: effectiveness p = {p:.3g}, bias d = {d:.3g} rad", \
                _COLORS["fault"]
        else:
            text, color = "no fault", _COLORS["ok"]
        img.paste(self._static_header(text, color), (0, 0))
        delta = float(s.delta[k])
        draw.text((8, 24), f"t = {s.t[k]:5.2f} s   steering delta = {delta:+.4f} rad "
                  f"({math.degrees(delta):+.2f}\u00b0)", fill=_COLORS["text"], font=self.font)
        gx0, gx1, gy = w - 170, w - 10, 30  # steering gauge, full scale +-steer_max
        draw.rectangle([gx0, gy - 6, gx1, gy + 6], fill=_COLORS["gauge"])
        mid = 0.5 * (gx0 + gx1)
        frac = max(-1.0, min(1.0, delta / s.steer_max)) if s.steer_max > 0 else 0.0
        # positive delta steers left: the gauge fills to the left of centre
        draw.rectangle([min(mid, mid - frac * 0.5 * (gx1 - gx0)), gy - 6,
                        max(mid, mid - frac * 0.5 * (gx1 - gx0)), gy + 6],
                       fill=_COLORS["fault"] if abs(frac) >= 1.0 else _COLORS["path"])
        draw.line([(mid, gy - 9), (mid, gy + 9)], fill=_COLORS["text"], width=1)


def render(scene: DriveScene, fps: float = DEFAULT_FPS, *,
           size: tuple[int, int] = SIZE, max_frames: int = MAX_FRAMES,
           progress: Callable[[int], None] | None = None) -> Animation:
    """Draw the frames of a scene.

    Parameters
    ----------
    scene
        What to show.
    fps
        Frames per second of simulated time.
    size
        Frame size (width, height) [px].
    max_frames
        Frame budget: a longer run is decimated (see :func:`frame_times`).
    progress
        Called with 1 after each frame.

    Returns
    -------
    Animation
        The frames.
    """
    check_fps(fps)
    times, note = frame_times(float(scene.t[-1] - scene.t[0]), fps, max_frames)
    times = times + float(scene.t[0])
    idx = np.clip(np.searchsorted(scene.t, times - 1e-9), 0, len(scene.t) - 1)
    finite = np.isfinite(scene.x) & np.isfinite(scene.y) & np.isfinite(scene.psi)
    last_ok = int(np.flatnonzero(finite)[-1]) if finite.any() else 0
    idx = np.minimum(idx, last_ok)  # a diverged run: the last finite pose stays on screen
    painter = _Painter(scene, size)
    frames = []
    for k in idx:
        frames.append(painter.frame(int(k)))
        if progress is not None:
            progress(1)
    return Animation(frames, times, fps, note)


_PALETTE_COLORS = 256


def _palette_frames(frames: Sequence[Image.Image]) -> list[Image.Image]:
    """Frames on one shared 256-colour palette (the first frame's), without dithering."""
    from PIL import Image

    first = frames[0].quantize(colors=_PALETTE_COLORS, method=Image.Quantize.MEDIANCUT)
    return [first] + [f.quantize(palette=first, dither=Image.Dither.NONE) for f in frames[1:]]


def gif_bytes(anim: Animation) -> bytes:
    """The animation as an endlessly looping GIF.

    Parameters
    ----------
    anim
        The frames.

    Returns
    -------
    bytes
        The GIF file.
    """
    return _gif(_palette_frames(anim.frames), anim.fps)


def _gif(frames: Sequence[Image.Image], fps: float) -> bytes:
    buf = io.BytesIO()
    frames[0].save(buf, format="GIF", save_all=True, append_images=list(frames[1:]),
                   duration=round(1000.0 / fps), loop=0, optimize=False, disposal=1)
    return buf.getvalue()


def _pngs(frames: Sequence[Image.Image]) -> list[bytes]:
    out = []
    for f in frames:
        buf = io.BytesIO()
        f.save(buf, format="PNG", optimize=False, compress_level=6)
        out.append(buf.getvalue())
    return out


@dataclass(frozen=True)
class Encoded:
    """An animation encoded once for both uses: the GIF file and the report's frames.

    Attributes
    ----------
    gif : bytes
        The GIF file (every frame, at ``fps``).
    pngs : list of bytes
        One frame in ``html_every`` as a palette PNG (the report's player).
    times : ndarray
        Simulation time [s] of each PNG frame.
    fps : float
        Playback rate of the PNG frames [frames/s] (the same speed as the GIF).
    note : str or None
        The decimation note, if any.
    """

    gif: bytes
    pngs: list[bytes]
    times: FloatArray
    fps: float
    note: str | None


def encode(anim: Animation, html_every: int = 2) -> Encoded:
    """Quantize the frames once; return the GIF and the report's PNG frames.

    Parameters
    ----------
    anim
        The frames.
    html_every
        Keep one frame in ``html_every`` for the report (the page is smaller; it plays at
        the same speed with fewer frames a second).

    Returns
    -------
    Encoded
        GIF and PNGs.
    """
    frames = _palette_frames(anim.frames)
    return Encoded(_gif(frames, anim.fps), _pngs(frames[::html_every]),
                   anim.times[::html_every], anim.fps / html_every, anim.note)


def mp4_bytes(anim: Animation) -> bytes:
    """The animation as an H.264 MP4 (needs imageio-ffmpeg, which ships ffmpeg).

    Parameters
    ----------
    anim
        The frames.

    Returns
    -------
    bytes
        The MP4 file.
    """
    ffmpeg = _ffmpeg()
    w, h = anim.frames[0].size
    fd, tmp = tempfile.mkstemp(suffix=".mp4", prefix=".ohmdrive-anim-")
    os.close(fd)
    try:
        writer = ffmpeg.write_frames(tmp, (w, h), fps=anim.fps, codec="libx264",
                                     pix_fmt_out="yuv420p", macro_block_size=8,
                                     quality=7, ffmpeg_log_level="error")
        writer.send(None)
        for frame in anim.frames:
            writer.send(frame.tobytes())
        writer.close()
        return Path(tmp).read_bytes()
    finally:
        os.unlink(tmp)


def write_animation(anim: Animation, path: str | Path) -> None:
    """Write the animation atomically as GIF or MP4, by the suffix of ``path``.

    Parameters
    ----------
    anim
        The frames.
    path
        ``FILE.gif`` or ``FILE.mp4``.
    """
    target = check_target(path)
    data = gif_bytes(anim) if target.suffix.lower() == ".gif" else mp4_bytes(anim)
    write_bytes_atomic(target, data)


def frame_pngs(anim: Animation, every: int = 1) -> list[bytes]:
    """Every ``every``-th frame as a palette PNG (for the HTML report's frame player).

    Parameters
    ----------
    anim
        The frames.
    every
        Keep one frame in ``every``.

    Returns
    -------
    list of bytes
        PNG files.
    """
    return _pngs(_palette_frames(anim.frames[::every]))
