"""`ohmdrive animate` and the frames of plots/animation.py, checked against the geometry.

The rendered footprint is measured in pixels (area, orientation by principal axes) and
compared with the car's length x width rotated by psi; obstacles are found where
``x + vx t`` puts them; the fault line appears exactly while the trace has a fault.
"""

from __future__ import annotations

import io
import json
import math
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from PIL import Image

from ohmdrive.cli import main
from ohmdrive.planning import Obstacle, Road
from ohmdrive.plots import animation as A

SCEN = Path(__file__).resolve().parents[1] / "scenarios"
CAR = np.array(A._COLORS["car"])
OBSTACLE = np.array(A._COLORS["obstacle"])


def _scene(n: int = 201, psi: float = 0.0, vx_obstacle: float = 0.0, fault_at: float = 1e9,
           duration: float = 10.0) -> A.DriveScene:
    t = np.linspace(0.0, duration, n)
    faulty = t >= fault_at
    return A.DriveScene(
        t=t, x=10.0 * t, y=np.full(n, 1.75), psi=np.full(n, psi), delta=np.full(n, 0.05),
        p=np.where(faulty, 0.7, 1.0), d=np.where(faulty, 0.02, 0.0), length=4.8, width=1.9,
        lf=1.195, steer_max=0.6, road=Road(lanes=2, lane_width=3.5, length=100.0),
        obstacles=(Obstacle(x=40.0, y=5.25, length=4.5, width=1.8, vx=vx_obstacle),),
        path_x=None, path_y=None, title="test")


def _mask(img: Image.Image, color: np.ndarray) -> np.ndarray:
    arr = np.asarray(img, dtype=int)
    return np.all(arr == color, axis=2)


def _camera(scene: A.DriveScene, k: int) -> A._Camera:
    assert scene.road is not None
    return A._Camera(float(scene.x[k]), 0.5 * scene.road.width, A.SIZE)


@settings(max_examples=12, deadline=None)
@given(psi=st.floats(-1.2, 1.2))
def test_footprint_is_the_rotated_car(psi: float) -> None:
    scene = _scene(n=3, psi=psi)
    frame = A._Painter(scene, A.SIZE).frame(1)
    # the footprint: body, its white outline and the front wheels drawn on it
    mask = _mask(frame, CAR) | _mask(frame, np.array([255, 255, 255])) \
        | _mask(frame, np.array(A._COLORS["wheel"]))
    cam = _camera(scene, 1)
    # area: length x width at the camera's scale (wheels and outline cover a few pixels)
    expected = scene.length * scene.width * cam.scale**2
    assert mask.sum() == pytest.approx(expected, rel=0.1)
    # centre: the car's world position mapped by the camera
    rows, cols = np.nonzero(mask)
    u, v = cam.px(float(scene.x[1]), float(scene.y[1]))
    assert cols.mean() == pytest.approx(float(u), abs=1.5)
    assert rows.mean() == pytest.approx(float(v), abs=1.5)
    # orientation: the principal axis of the pixels is the heading (image y points down)
    cov = np.cov(np.vstack([cols - cols.mean(), -(rows - rows.mean())]))
    w, vecs = np.linalg.eigh(cov)
    major = vecs[:, np.argmax(w)]
    angle = math.atan2(major[1], major[0])
    diff = (angle - psi + math.pi / 2) % math.pi - math.pi / 2  # an axis has no sign
    assert abs(diff) < math.radians(2.0)


@pytest.mark.parametrize("vx", [0.0, 6.0])
def test_obstacles_where_they_are_at_each_instant(vx: float) -> None:
    scene = _scene(vx_obstacle=vx)
    painter = A._Painter(scene, A.SIZE)
    for k in (40, 60):  # instants at which the obstacle is wholly in view
        t = float(scene.t[k])
        mask = _mask(painter.frame(k), OBSTACLE)
        cam = _camera(scene, k)
        u, v = cam.px(40.0 + vx * t, 5.25)
        cols = np.nonzero(mask)[1]
        rows = np.nonzero(mask)[0]
        assert cols.mean() == pytest.approx(float(u), abs=1.5)
        assert rows.mean() == pytest.approx(float(v), abs=1.5)
        assert mask.sum() == pytest.approx(4.5 * 1.8 * cam.scale**2, rel=0.12)


def test_fault_line_shows_exactly_while_the_fault_is_active() -> None:
    scene = _scene(fault_at=3.0)
    painter = A._Painter(scene, A.SIZE)
    header = slice(0, A._HEADER)
    fault = np.array(A._COLORS["fault"])
    for k in (0, 29, 30, 100):
        red = _mask(painter.frame(k).crop((0, 0, 300, A._HEADER)), fault)[header].sum()
        assert (red > 50) == (scene.t[k] >= 3.0)


def test_frame_times_and_budget() -> None:
    times, note = A.frame_times(10.0, 20.0)
    assert len(times) == 201 and note is None
    assert times[-1] == pytest.approx(10.0)
    times, note = A.frame_times(200.0, 20.0, max_frames=3000)
    assert len(times) == 3000 and times[-1] == pytest.approx(200.0)
    assert note is not None and "4001 frames" in note and "decimated to 3000" in note


def test_gif_has_every_frame_at_the_rate() -> None:
    anim = A.render(_scene(n=101, duration=2.0), fps=10.0)
    gif = Image.open(io.BytesIO(A.gif_bytes(anim)))
    assert gif.n_frames == 21 and gif.info["duration"] == 100 and gif.size == A.SIZE
    enc = A.encode(anim)  # the report keeps one frame in 2, played at half the rate
    assert len(enc.pngs) == 11 and enc.fps == 5.0
    assert enc.times.tolist() == pytest.approx(anim.times[::2].tolist())
    assert Image.open(io.BytesIO(enc.gif)).n_frames == 21
    first = np.asarray(Image.open(io.BytesIO(enc.pngs[0])).convert("RGB"))
    assert first.shape == (A.SIZE[1], A.SIZE[0], 3)


def test_mp4_decodes_to_the_frames() -> None:
    imageio_ffmpeg = pytest.importorskip("imageio_ffmpeg")
    anim = A.render(_scene(n=101, duration=2.0), fps=10.0)
    data = A.mp4_bytes(anim)
    path = Path(__file__).parent / ".anim-test.mp4"
    try:
        path.write_bytes(data)
        reader = imageio_ffmpeg.read_frames(str(path))
        meta = reader.__next__()
        frames = list(reader)
    finally:
        path.unlink()
    assert tuple(meta["size"]) == A.SIZE and len(frames) == 21
    decoded = np.frombuffer(frames[5], dtype=np.uint8).reshape(A.SIZE[1], A.SIZE[0], 3)
    original = np.asarray(anim.frames[5], dtype=float)
    assert np.abs(decoded.astype(float) - original).mean() < 6.0  # lossy, but the same picture


@pytest.fixture(scope="module")
def run_dir(tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("anim") / "run"
    assert main(["simulate", str(SCEN / "lane-change-fault.toml"), "--out", str(out),
                 "--set", "simulation.duration=3.0", "--set", "fault.t=1.5",
                 "--quiet"]) == 0
    return out


def test_animate_writes_the_gif(run_dir: Path, tmp_path: Path,
                                capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "drive.gif"
    assert main(["animate", str(run_dir), "--out", str(out), "--quiet"]) == 0
    gif = Image.open(out)
    assert gif.n_frames == 61 and gif.info["duration"] == 50
    assert "61 frames" in capsys.readouterr().out


def test_animate_mp4(run_dir: Path, tmp_path: Path) -> None:
    pytest.importorskip("imageio_ffmpeg")
    out = tmp_path / "drive.mp4"
    assert main(["animate", str(run_dir), "--out", str(out), "--fps", "10", "--quiet"]) == 0
    assert out.read_bytes()[4:8] == b"ftyp"


def test_animate_decimates_a_run_over_the_budget(run_dir: Path, tmp_path: Path,
                                                 capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "short.gif"
    assert main(["animate", str(run_dir), "--out", str(out), "--max-frames", "25",
                 "--quiet"]) == 0
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "decimated to 25 frames" in err
    assert Image.open(out).n_frames == 25


def test_animate_uses_the_overrides_of_the_run(run_dir: Path) -> None:
    record = json.loads((run_dir / "run.json").read_text())
    assert record["overrides"] == {"simulation.duration": 3.0, "fault.t": 1.5}
    assert "ohmdrive simulate" in record["command"]
    assert (run_dir / "scenario.toml").read_text() == (SCEN / "lane-change-fault.toml").read_text()
    from ohmdrive.rundir import load_run

    assert load_run(run_dir).scenario.duration == 3.0


def _error(argv: list[str], capsys: pytest.CaptureFixture[str]) -> str:
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1, err
    return err


def test_animate_folder_without_trace(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "x.gif"
    err = _error(["animate", str(tmp_path), "--out", str(out)], capsys)
    assert f"{tmp_path}: trace.csv: no trace in this folder" in err
    assert not out.exists()


def test_animate_folder_without_scenario(run_dir: Path, tmp_path: Path,
                                         capsys: pytest.CaptureFixture[str]) -> None:
    bare = tmp_path / "bare"
    bare.mkdir()
    (bare / "trace.csv").write_bytes((run_dir / "trace.csv").read_bytes())
    err = _error(["animate", str(bare), "--out", str(tmp_path / "x.gif")], capsys)
    assert "scenario.toml: no scenario file in this folder" in err


@pytest.mark.parametrize("name", ["x.avi", "x"])
def test_animate_unknown_suffix(run_dir: Path, tmp_path: Path, name: str,
                                capsys: pytest.CaptureFixture[str]) -> None:
    err = _error(["animate", str(run_dir), "--out", str(tmp_path / name)], capsys)
    assert "--out: unknown animation format" in err and "use .gif or .mp4" in err
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize("fps", ["0", "-3", "nan", "500"])
def test_animate_bad_fps(run_dir: Path, tmp_path: Path, fps: str,
                         capsys: pytest.CaptureFixture[str]) -> None:
    err = _error(["animate", str(run_dir), "--out", str(tmp_path / "a.gif"), "--fps", fps],
                 capsys)
    assert "--fps: must be > 0 and <= 120" in err


def test_animate_bad_budget(run_dir: Path, tmp_path: Path,
                            capsys: pytest.CaptureFixture[str]) -> None:
    err = _error(["animate", str(run_dir), "--out", str(tmp_path / "a.gif"),
                  "--max-frames", "1"], capsys)
    assert "--max-frames: must be >= 2" in err


def test_diverged_run_keeps_the_last_finite_pose() -> None:
    scene = _scene(n=101, duration=2.0)
    x = scene.x.copy()
    x[60:] = np.nan
    anim = A.render(replace(scene, x=x), fps=10.0)
    assert len(anim.frames) == 21
    assert _mask(anim.frames[-1], CAR).sum() > 100  # the car is still drawn


def test_a_run_without_road_is_drawn_on_a_grid() -> None:
    scene = replace(_scene(n=21, duration=2.0), road=None, obstacles=())
    frame = A._Painter(scene, A.SIZE).frame(10)
    assert _mask(frame, np.array(A._COLORS["asphalt"])).sum() == 0
    assert _mask(frame, np.array(A._COLORS["grid"])).sum() > 100  # the 10 m grid lines
    assert _mask(frame, CAR).sum() > 500
