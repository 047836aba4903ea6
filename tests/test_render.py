"""Tests for hit_sim.render: headless video from a saved trace."""

from __future__ import annotations

import io
import os
import zipfile

os.environ.setdefault("MUJOCO_GL", "egl")  # tests are an entry point (STYLE.md item 10)

import subprocess
import sys
from pathlib import Path

import imageio.v3 as iio
import mujoco
import numpy as np
import pytest

from hit_sim.cell.scene import build_model
from hit_sim.config import OutputConfig
from hit_sim.errors import ConfigError, HitSimError, ModelError
from hit_sim.render import (
    FrameState,
    OverlayInfo,
    benchmark_render,
    draw_overlay,
    ensure_gl_backend,
    frame_indices,
    render_frames,
    states_from_trace,
    write_video,
)

# Another test module may have imported mujoco before MUJOCO_GL was set; mujoco
# reads it once, so switch its GL backend explicitly (as the CLI does).
ensure_gl_backend()

LOW = ("part_1", "part_2", "part_3", "part_4", "prep_area", "failure_recovery")
HIGH = ("coexistence", "cooperation")

_XML = """
<mujoco>
  <worldbody>
    <light pos="0 0 3" dir="0 0 -1"/>
    <camera name="top" pos="0 0 2" xyaxes="1 0 0 0 1 0"/>
    <camera name="side" pos="0 -2 0.6" xyaxes="1 0 0 0 0.3 1"/>
    <geom type="plane" size="1 1 0.1" rgba="0.6 0.6 0.6 1"/>
    <body name="box" pos="0 0 0.2">
      <freejoint/>
      <geom type="box" size="0.1 0.1 0.1" rgba="1 0 0 1"/>
    </body>
    <body name="human_wrist" mocap="true" pos="0.3 0 0.3">
      <geom type="sphere" size="0.06" rgba="0 0 1 1" contype="0" conaffinity="0"/>
    </body>
  </worldbody>
</mujoco>
"""

CFG = OutputConfig(width=96, height=64)


@pytest.fixture(scope="module")
def model() -> mujoco.MjModel:
    return mujoco.MjModel.from_xml_string(_XML)


def _trace(model: mujoco.MjModel, n: int = 30) -> dict[str, np.ndarray]:
    """A 30 Hz trace: the box slides along x, the wrist along y; ground truth switches halfway."""
    t = np.arange(n) / 30.0
    qpos = np.tile(model.qpos0, (n, 1))
    qpos[:, 0] = np.linspace(-0.6, 0.6, n)
    mocap_pos = np.zeros((n, 1, 3))
    mocap_pos[:, 0] = [0.3, 0.0, 0.3]
    mocap_pos[:, 0, 1] = np.linspace(-0.6, 0.6, n)
    mocap_quat = np.zeros((n, 1, 4))
    mocap_quat[..., 0] = 1.0
    gt_low = np.where(np.arange(n) < n // 2, 1, 4)
    p_low = np.full((n, len(LOW)), 0.1)
    p_low[np.arange(n), gt_low] = 0.5
    return {
        "t": t, "qpos": qpos, "mocap_pos": mocap_pos, "mocap_quat": mocap_quat,
        "mode": (np.arange(n) >= n // 2).astype(int), "gt_low": gt_low,
        "gt_high": (np.arange(n) >= n // 2).astype(int), "p_low": p_low,
        "p_high": np.tile([0.6, 0.4], (n, 1)),
        "low_labels": np.array(LOW), "high_labels": np.array(HIGH),
    }


def test_frame_indices_resample_by_time() -> None:
    t = np.arange(6) / 30.0
    np.testing.assert_array_equal(frame_indices(t, 30.0), [0, 1, 2, 3, 4, 5])
    np.testing.assert_array_equal(frame_indices(t, 15.0), [0, 2, 4])
    np.testing.assert_array_equal(frame_indices(t, 60.0), [0, 0, 1, 1, 2, 2, 3, 3, 4, 4, 5, 5])
    with pytest.raises(HitSimError, match="strictly increasing"):
        frame_indices(np.array([0.0, 0.1, 0.1]), 30.0)
    with pytest.raises(ConfigError, match=r"^fps must be > 0, got 0.0$"):
        frame_indices(t, 0.0)
    with pytest.raises(ConfigError, match=r"^default='vulkan' is not a GL backend; allowed: egl, osmesa, glfw, glx$"):
        ensure_gl_backend("vulkan", probe=False)


@pytest.mark.slow
@pytest.mark.parametrize("fps", [30.0, 15.0])
def test_write_video_reads_back(model: mujoco.MjModel, tmp_path: Path, fps: float) -> None:
    trace = _trace(model)
    snapshot = {k: np.array(v, copy=True) for k, v in trace.items()}
    cfg = OutputConfig(width=CFG.width, height=CFG.height, fps=fps)
    path = write_video(model, trace, tmp_path / "video.mp4", cfg)
    assert path == tmp_path / "video.mp4" and path.is_file()
    assert not list(tmp_path.glob("*.partial*"))
    frames = iio.imread(path)
    duration = trace["t"].size / 30.0
    assert abs(frames.shape[0] - duration * fps) <= 1
    assert frames.shape[1:] == (CFG.height, 2 * CFG.width, 3)
    # Not blank, and the scene moves: first and last frames differ clearly.
    assert frames[0].std() > 10.0
    assert np.abs(frames[0].astype(float) - frames[-1].astype(float)).mean() > 2.0
    # The saved trace is only read.
    for key, value in snapshot.items():
        np.testing.assert_array_equal(trace[key], value)


@pytest.mark.slow
def test_write_video_from_npz_without_overlay(model: mujoco.MjModel, tmp_path: Path) -> None:
    trace = _trace(model, n=12)
    npz = tmp_path / "trace.npz"
    np.savez(npz, **trace)
    cfg = OutputConfig(width=65, height=65)  # odd sizes are padded to even for yuv420p
    frames = iio.imread(write_video(model, npz, tmp_path / "v.mp4", cfg, overlay=False))
    assert frames.shape == (12, 66, 130, 3)


def test_render_frames_matches_states(model: mujoco.MjModel) -> None:
    trace = _trace(model, n=4)
    frames = list(render_frames(model, states_from_trace(trace, 30.0, overlay=False), CFG,
                                overlay=False))
    assert len(frames) == 4
    assert all(f.shape == (64, 192, 3) and f.dtype == np.uint8 for f in frames)
    # The same state renders the same image: rendering is a function of the state.
    again = next(render_frames(model, states_from_trace(trace, 30.0, overlay=False), CFG,
                               overlay=False))
    np.testing.assert_array_equal(frames[0], again)


def test_overlay_draws_on_a_copy() -> None:
    frame = np.zeros((360, 480, 3), dtype=np.uint8)
    info = OverlayInfo(1.5, 1, 2, 1, np.linspace(0.0, 1.0, 6), np.array([0.2, 0.8]), LOW, HIGH)
    out = draw_overlay(frame, info)
    assert frame.max() == 0
    assert out.shape == frame.shape
    # Text and bars sit in the top-left panel; the rest of the frame is untouched.
    assert out[:200, :240].max() > 200
    assert out[250:, 300:].max() == 0


def test_unknown_camera_lists_available(model: mujoco.MjModel) -> None:
    state = FrameState(model.qpos0, np.zeros((1, 3)), np.array([[1.0, 0, 0, 0]]))
    with pytest.raises(ModelError, match=r"camera 'front' does not exist.*top, side"):
        next(render_frames(model, [state], OutputConfig(views=("front",)), overlay=False))


def test_trace_without_render_state_is_rejected(model: mujoco.MjModel, tmp_path: Path) -> None:
    trace = _trace(model)
    del trace["qpos"]
    with pytest.raises(HitSimError, match="trace lacks qpos"):
        write_video(model, trace, tmp_path / "v.mp4", CFG)
    assert not list(tmp_path.iterdir())


def test_benchmark_render_reports_rate(model: mujoco.MjModel) -> None:
    result = benchmark_render(model, CFG, frames=3)
    assert result["frames"] == 3 and result["views"] == ["top", "side"]
    assert result["render_fps"] > 0.0


def _ensure_in_subprocess(env_value: str | None,
                          import_mujoco_first: bool = True,
                          **extra_env: str) -> subprocess.CompletedProcess[str]:
    env = {k: v for k, v in os.environ.items() if k not in ("MUJOCO_GL", "PYOPENGL_PLATFORM")}
    env.update(extra_env)
    if env_value is not None:
        env["MUJOCO_GL"] = env_value
    # With mujoco imported first (it reads MUJOCO_GL once) the backend must still switch.
    code = (("import mujoco\n" if import_mujoco_first else "") + "import os\n"
            "from hit_sim.render import ensure_gl_backend\n"
            "print(ensure_gl_backend(), os.environ['MUJOCO_GL'])\n")
    return subprocess.run([sys.executable, "-c", code], env=env, capture_output=True,
                          text=True, timeout=60)


def _hit_sim_error_line(stderr: str) -> str:
    """The traceback's error line (the exception raised by hit_sim), wherever it stands."""
    lines = [ln for ln in stderr.splitlines() if ln.startswith("hit_sim.errors.")]
    assert len(lines) == 1, stderr
    return lines[0]


def test_ensure_gl_backend_defaults_to_egl() -> None:
    result = _ensure_in_subprocess(None)
    assert result.returncode == 0, result.stderr
    assert result.stdout.split() == ["egl", "egl"]


def test_ensure_gl_backend_rejects_unknown_backend() -> None:
    # (mujoco itself refuses to import with an invalid MUJOCO_GL, so import it after.)
    result = _ensure_in_subprocess("nonsense", import_mujoco_first=False)
    assert result.returncode != 0
    last = result.stderr.strip().splitlines()[-1]
    assert "HitSimError: MUJOCO_GL: unknown OpenGL backend (got 'nonsense'; expected egl or osmesa" in last


def test_ensure_gl_backend_names_what_to_install() -> None:
    result = _ensure_in_subprocess("osmesa")
    if result.returncode == 0:
        assert result.stdout.split() == ["osmesa", "osmesa"]
    else:  # libosmesa6 missing: the error says what to install, and nothing follows it
        line = _hit_sim_error_line(result.stderr)
        assert line.startswith("hit_sim.errors.HitSimError: OSMesa not available: install libosmesa6 (Debian)")
        assert result.stderr.strip().endswith(line)


def test_unusable_backend_is_one_line_hit_sim_error() -> None:
    # A conflicting PyOpenGL platform makes the OSMesa backend fail to load on any machine.
    result = _ensure_in_subprocess("osmesa", PYOPENGL_PLATFORM="egl")
    assert result.returncode != 0
    line = _hit_sim_error_line(result.stderr)
    assert line.startswith("hit_sim.errors.HitSimError: OSMesa not available: install libosmesa6")
    assert result.stderr.strip().endswith(line)


@pytest.mark.slow
def test_real_scene_video(tmp_path: Path) -> None:
    """The work cell from hit_sim.cell.scene renders through both contract cameras."""
    model = build_model()
    n = 6
    data = mujoco.MjData(model)
    mocap_pos = np.repeat(data.mocap_pos[None], n, axis=0)
    mocap_pos[:, :, 0] += np.linspace(0.0, 0.2, n)[:, None]  # the hand sweeps along x
    trace = {"t": np.arange(n) / 30.0, "qpos": np.repeat(model.qpos0[None], n, axis=0),
             "mocap_pos": mocap_pos, "mocap_quat": np.repeat(data.mocap_quat[None], n, axis=0)}
    frames = iio.imread(write_video(model, trace, tmp_path / "v.mp4", CFG, overlay=False))
    assert frames.shape == (n, CFG.height, 2 * CFG.width, 3)
    assert frames[0].std() > 10.0


@pytest.fixture(scope="module")
def run_dir(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A real run's folder (6 s of trial, no figures) to render from."""
    from hit_sim.run import main as run_main

    out = tmp_path_factory.mktemp("render_cli") / "run"
    hit = Path(__file__).resolve().parents[1] / "scenarios" / "hit.yaml"
    assert run_main([str(hit), "--out", str(out), "--set", "time_limit=6", "--set", "output.figures=false"]) == 0
    return out


def _broken_copy(run_dir: Path, folder: Path, case: str) -> Path:
    import shutil

    folder.mkdir()
    shutil.copy(run_dir / "scenario.resolved.yaml", folder)
    good = (run_dir / "trace.npz").read_bytes()
    bad = {"truncated": good[: len(good) // 2], "empty": b"", "random bytes": os.urandom(4096)}
    if case in bad:
        (folder / "trace.npz").write_bytes(bad[case])
        return folder
    with np.load(run_dir / "trace.npz") as npz:
        trace = {k: npz[k] for k in npz.files}
    n = len(trace["t"])
    if case == "1e9 s":  # a valid archive whose times span 1e9 s
        trace["t"] = trace["t"] * 1e9 / trace["t"][-1]
    elif case == "text t":
        trace["t"] = np.array([f"{x}" for x in trace["t"]])
    elif case == "0-d qpos":
        trace["qpos"] = np.array(1.0)
    elif case == "1-D p_low":
        trace["p_low"] = trace["p_low"][:, 0]
    elif case == "short p_low":
        trace["p_low"] = trace["p_low"][: n // 2]
    elif case == "mocap shape":
        trace["mocap_pos"] = trace["mocap_pos"][:, :, :2]
    elif case == "labels":
        trace["mode"] = trace["mode"] + 0.5
    elif case == "NaN qpos":  # drew a video with the robot and the person missing
        trace["qpos"] = np.where(np.arange(n)[:, None] >= n // 2, np.nan, trace["qpos"])
    elif case == "plain .npy":
        with (folder / "trace.npz").open("wb") as fh:
            np.save(fh, trace["qpos"])
        return folder
    elif case == "1e11 elements":  # a header that claims far more than the file holds
        buf = io.BytesIO()
        np.lib.format.write_array_header_1_0(buf, {"descr": "<f8", "fortran_order": False, "shape": (10**11,)})
        with zipfile.ZipFile(folder / "trace.npz", "w") as archive:
            archive.writestr("t.npy", buf.getvalue())
        return folder
    np.savez(folder / "trace.npz", **trace)
    return folder


@pytest.mark.parametrize(("case", "message"), [
    ("truncated", "trace.npz: not a readable trace.npz ("), ("empty", "trace.npz: not a readable trace.npz ("),
    ("random bytes", "trace.npz: not a readable trace.npz ("),
    ("1e9 s", "trace 't' spans 1.01e+09 s (expected at most 3636 s"),
    ("text t", "trace 't' is not numbers (got dtype <U"), ("0-d qpos", "trace 'qpos' has shape () (expected ("),
    ("1-D p_low", "trace 'p_low' has shape ("), ("short p_low", "trace 'p_low' has shape ("),
    ("mocap shape", "trace 'mocap_pos' has shape ("), ("labels", "trace 'mode' holds values that are not whole"),
    ("plain .npy", "not a readable trace.npz (not an .npz archive"),
    ("NaN qpos", "trace 'qpos' holds NaN or inf in "),
    ("1e11 elements", "its arrays would take 7.63e+05 MB, more than 256 MB"),
])
def test_render_cli_refuses_a_bad_trace_in_one_line(run_dir: Path, tmp_path: Path, case: str, message: str,
                                                    capsys: pytest.CaptureFixture[str]) -> None:
    from hit_sim.render import main as render_main

    folder = _broken_copy(run_dir, tmp_path / "bad", case)
    assert render_main([str(folder)]) == 2
    err = capsys.readouterr().err.splitlines()
    assert len(err) == 1 and err[0].startswith("hit_sim: error: ") and message in err[0], err
    assert sorted(p.name for p in folder.iterdir()) == ["scenario.resolved.yaml", "trace.npz"]


@pytest.mark.slow
@pytest.mark.parametrize("sig", [2, 15, 1])  # SIGINT, SIGTERM, SIGHUP
def test_signals_stop_render_with_one_line_and_no_partial_file(run_dir: Path, tmp_path: Path, sig: int) -> None:
    import signal
    import time

    out = tmp_path / "v.mp4"
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(Path(__file__).resolve().parents[1]),
                                                        os.environ.get("PYTHONPATH", "")])}
    proc = subprocess.Popen([sys.executable, "-m", "hit_sim.render", str(run_dir), "--out", str(out)],
                            env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    deadline = time.monotonic() + 60
    while not (tmp_path / "v.partial.mp4").exists():
        assert proc.poll() is None and time.monotonic() < deadline, proc.communicate()
        time.sleep(0.01)
    proc.send_signal(sig)
    stdout, stderr = proc.communicate(timeout=60)
    assert proc.returncode == 128 + sig
    assert stderr.splitlines() == [f"hit_sim: interrupted by {signal.Signals(sig).name}; no video written to {out}"]
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize("case", ["/dev/null", "no extension", "read-only", "under a file", "a folder named .mp4"])
def test_render_refuses_an_unwritable_video_path_before_any_frame(run_dir: Path, tmp_path: Path, case: str,
                                                                  capsys: pytest.CaptureFixture[str]) -> None:
    from hit_sim.render import main as render_main

    if case == "/dev/null":
        out, message = Path("/dev/null"), "is not an .mp4 file name"
    elif case == "no extension":
        out, message = tmp_path / "video", "is not an .mp4 file name"
    elif case == "read-only":
        (tmp_path / "ro").mkdir(mode=0o500)
        out, message = tmp_path / "ro" / "v.mp4", "cannot write into"
        if os.access(tmp_path / "ro", os.W_OK):
            pytest.skip("root may write anywhere")
    elif case == "under a file":
        (tmp_path / "file").write_text("x")
        out, message = tmp_path / "file" / "v.mp4", "is a file, not a folder"
    else:
        (tmp_path / "x.mp4").mkdir()
        out, message = tmp_path / "x.mp4", "exists and is not a file"
    before = sorted(tmp_path.rglob("*"))
    assert render_main([str(run_dir), "--out", str(out)]) == 2
    err = capsys.readouterr().err.splitlines()
    assert len(err) == 1 and err[0].startswith("hit_sim: error: --out: ") and message in err[0], err
    assert sorted(tmp_path.rglob("*")) == before


def test_fuzzed_traces_are_refused_in_one_line_or_read_whole(run_dir: Path, tmp_path: Path) -> None:
    """A few hundred seeded damages of a real trace.npz (bytes flipped or cut, arrays dropped,
    reshaped, retyped or cut short): each is refused with one HitSimError line, or it is read
    and checked and every frame's state comes out of it (what the renderer draws)."""
    from hit_sim.cell import scene
    from hit_sim.errors import HitSimError
    from hit_sim.render import _load_trace, check_trace, frame_indices, states_from_trace
    from hit_sim.scenario import load_scenario

    model = scene.build_model(load_scenario(run_dir / "scenario.resolved.yaml").scene)
    good = (run_dir / "trace.npz").read_bytes()
    with np.load(run_dir / "trace.npz") as npz:
        arrays = {k: npz[k] for k in npz.files}
    rng = np.random.default_rng(29)
    path = tmp_path / "trace.npz"
    refused = read = 0
    for _ in range(300):
        kind = rng.integers(4)
        if kind == 0:  # bytes flipped
            raw = bytearray(good)
            for i in rng.integers(0, len(raw), rng.integers(1, 20)):
                raw[i] ^= int(rng.integers(1, 256))
            path.write_bytes(bytes(raw))
        elif kind == 1:  # cut short
            path.write_bytes(good[: int(rng.integers(0, len(good)))])
        else:  # arrays dropped, reshaped, retyped or cut
            trace = dict(arrays)
            key = str(rng.choice(sorted(trace)))
            arr = trace[key]
            how = rng.integers(4)
            if how == 0:
                del trace[key]
            elif how == 1:
                trace[key] = arr.reshape(-1)
            elif how == 2:
                trace[key] = arr.astype(str) if kind == 2 or arr.dtype.kind not in "biuf" else arr * np.nan
            else:
                trace[key] = arr[: int(rng.integers(0, max(len(arr), 1)))] if arr.ndim else arr
            np.savez(path, **trace)
        try:
            trace = _load_trace(path)
            check_trace(trace, model)
            frames = frame_indices(np.asarray(trace["t"], dtype=float), 30.0)
            states = list(states_from_trace(trace, 30.0))
        except HitSimError as exc:
            assert "\n" not in str(exc) and str(exc), exc
            refused += 1
            continue
        assert len(states) == len(frames) and all(s.qpos.shape == (model.nq,) for s in states)
        read += 1
    assert refused > 100 and read > 10  # both outcomes met (flipped bytes inside a value read whole)
