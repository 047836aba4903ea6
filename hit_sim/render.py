"""Headless rendering: a function from saved states to video frames.

A trial records, per 30 Hz tick, everything a renderer needs (``qpos``,
``mocap_pos``, ``mocap_quat`` in ``trace.npz``). Rendering sets those into a
fresh ``MjData``, runs ``mj_forward`` and draws the scenario's cameras side
by side, so a video made during a run and one made later from the saved trace
are the same, and rendering can never change a trial's results.

The OpenGL backend is chosen by ``MUJOCO_GL``; :func:`ensure_gl_backend` is
for command-line entry points only (nothing here touches the environment at
import time).
"""

from __future__ import annotations

if __name__ == "__main__":  # a stop signal while this command loads waits for interrupt.command
    from hit_sim.interrupt import hold_while_loading

    hold_while_loading()

import gc
import importlib
import os
import struct
import sys
import time
import zipfile
import zlib
from collections.abc import Iterable, Iterator, Mapping, Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any, NamedTuple

import numpy as np

from hit_sim.config import OutputConfig
from hit_sim.errors import ConfigError, HitSimError, ModelError

if TYPE_CHECKING:
    import mujoco

    from hit_sim.config import Scenario

__all__ = [
    "FrameState",
    "OverlayInfo",
    "benchmark_render",
    "draw_overlay",
    "ensure_gl_backend",
    "frame_indices",
    "render_frames",
    "reuse_renderer",
    "states_from_trace",
    "write_video",
]

_GL_HINTS: dict[str, str] = {
    "egl": "EGL not available: install libegl1 and libgl1-mesa-dri (Debian) or set MUJOCO_GL=osmesa",
    "osmesa": "OSMesa not available: install libosmesa6 (Debian) or set MUJOCO_GL=egl",
    "glfw": "GLFW needs a display: set MUJOCO_GL=egl (or osmesa) for headless rendering",
    "glx": "GLX needs a display: set MUJOCO_GL=egl (or osmesa) for headless rendering",
}
_GL_BACKENDS: tuple[str, ...] = ("egl", "osmesa", "glfw", "glx")
# The longest trace a trial can write (Scenario.time_limit's upper bound) [s], with a margin.
MAX_TRACE_SECONDS = 3600.0 * 1.01
_GL_MODULE = "mujoco.rendering.classic.gl_context"


def ensure_gl_backend(default: str = "egl", *, probe: bool = True) -> str:
    """Choose MuJoCo's OpenGL backend for an entry point, and check that it works.

    ``MUJOCO_GL`` defaults to ``default`` when unset. If ``mujoco`` was imported
    before (it reads ``MUJOCO_GL`` once), its GL context module is reloaded so
    the choice takes effect. Call this from command-line entry points only.

    Args:
        default: backend used when ``MUJOCO_GL`` is unset: egl | osmesa | glfw | glx.
        probe: create and free a 1 x 1 context to check the backend.

    Returns:
        The backend in use (lower case).

    Raises:
        HitSimError: one line naming the backend and what to install or set.
    """
    if default not in _GL_BACKENDS:
        raise ConfigError(f"default={default!r} is not a GL backend; allowed: {', '.join(_GL_BACKENDS)}")
    backend = os.environ.get("MUJOCO_GL", "").strip().lower()
    if not backend:
        os.environ["MUJOCO_GL"] = backend = default
    if backend not in _GL_BACKENDS:
        raise HitSimError(f"MUJOCO_GL: unknown OpenGL backend (got {backend!r}; expected egl or osmesa, which "
                          "render without a display, or glfw or glx, which need one)")
    hint = _GL_HINTS[backend]
    failure = None
    # A GL context whose construction failed complains from its __del__ when it is freed
    # ("Exception ignored in ... GLContext.__del__"): free it here, silently, so the error
    # below stays the one line a user sees.
    unraisable_hook = sys.unraisablehook
    sys.unraisablehook = _ignore_unraisable
    try:
        try:
            gl_module = sys.modules.get(_GL_MODULE)
            if gl_module is None:
                gl_module = importlib.import_module(_GL_MODULE)
            elif getattr(gl_module, "_MUJOCO_GL", backend) != backend:
                gl_module = importlib.reload(gl_module)
            if probe:
                context = gl_module.GLContext(1, 1)
                context.make_current()
                context.free()
        except Exception as err:  # noqa: BLE001 - any failure here means "backend unusable"
            detail = str(err).splitlines()[0] if str(err) else type(err).__name__
            failure = f"{hint} (MUJOCO_GL={backend}: {detail})"
        gc.collect()  # (the half-built context, once the exception that held it is gone)
    finally:
        sys.unraisablehook = unraisable_hook
    if failure is not None:
        raise HitSimError(failure)
    return backend


def _ignore_unraisable(_: object) -> None:
    """``sys.unraisablehook`` that drops the report (see :func:`ensure_gl_backend`)."""


class OverlayInfo(NamedTuple):
    """What the overlay shows for one frame.

    Attributes:
        t: trial time [s].
        mode: active module, 0 coexistence, 1 cooperation.
        gt_low, gt_high: ground-truth intention indices (into the labels).
        p_low: (k,) low-level probabilities; p_high: (2,) high-level probabilities.
        low_labels, high_labels: names behind the indices.
    """

    t: float
    mode: int
    gt_low: int
    gt_high: int
    p_low: np.ndarray
    p_high: np.ndarray
    low_labels: tuple[str, ...]
    high_labels: tuple[str, ...]


class FrameState(NamedTuple):
    """The state one frame shows: (nq,) qpos, (nmocap, 3) mocap_pos, (nmocap, 4) mocap_quat."""

    qpos: np.ndarray
    mocap_pos: np.ndarray
    mocap_quat: np.ndarray
    overlay: OverlayInfo | None = None


_MODE_NAMES = ("coexistence", "cooperation")
# Module colours shared with the figures: blue coexistence, orange cooperation (paper Fig. 5).
# Lightened blue so that it stays legible on the dark overlay panel.
_MODE_RGB = ((90, 160, 240), (255, 127, 14))


def frame_indices(t: np.ndarray, fps: float) -> np.ndarray:
    """Indices of the trace ticks shown by each video frame (sample and hold by time).

    The trace covers ``n * dt`` seconds, ``dt`` its median tick spacing; the video
    has ``round(n * dt * fps)`` frames at times ``t[0] + k / fps``, each showing
    the last tick at or before its time. At ``fps = 1 / dt`` every tick is one frame.

    Args:
        t: (n,) tick times [s], increasing.
        fps: video frame rate [Hz].

    Returns:
        (frames,) int indices into the trace.
    """
    t = np.asarray(t, dtype=float)
    if t.ndim != 1 or t.size == 0:
        raise HitSimError(f"trace 't' must be a non-empty 1-D array, got shape {t.shape}")
    if not fps > 0.0:
        raise ConfigError(f"fps must be > 0, got {fps!r}")
    if not np.all(np.isfinite(t)):
        raise HitSimError("trace 't' holds non-finite times")
    if t.size == 1:
        return np.zeros(1, dtype=np.int64)
    if np.any(np.diff(t) <= 0.0):
        raise HitSimError("trace 't' must be strictly increasing")
    dt = float(np.median(np.diff(t)))
    span = t.size * dt
    if span > MAX_TRACE_SECONDS:
        raise HitSimError(f"trace 't' spans {span:.3g} s (expected at most {MAX_TRACE_SECONDS:.0f} s, "
                          "the longest trial a scenario allows)")
    n_frames = max(1, int(round(span * fps)))
    frame_t = t[0] + np.arange(n_frames) / fps
    # Half a microsecond of slack so that frame times equal to tick times pick that tick.
    idx = np.searchsorted(t, frame_t + 5e-7, side="right") - 1
    return np.clip(idx, 0, t.size - 1)


def _labels(trace: Mapping[str, Any], key: str, count: int) -> tuple[str, ...]:
    if key in trace:
        return tuple(str(s) for s in np.asarray(trace[key]).tolist())
    return tuple(str(i) for i in range(count))


def states_from_trace(trace: Mapping[str, Any], fps: float = 30.0,
                      overlay: bool = True) -> Iterator[FrameState]:
    """The frames' states of a saved trace, resampled by time to ``fps``.

    Args:
        trace: the ``trace.npz`` contents (:mod:`hit_sim.study.trace`): needs ``t``, ``qpos``
            (n, nq), ``mocap_pos`` (n, nmocap, 3), ``mocap_quat`` (n, nmocap, 4);
            with ``overlay`` also ``mode``, ``gt_low``, ``gt_high``, ``p_low``, ``p_high``.
        fps: video frame rate [Hz].
        overlay: attach an :class:`OverlayInfo` to each state.
    """
    required = ["t", "qpos", "mocap_pos", "mocap_quat"]
    if overlay:
        required += ["mode", "gt_low", "gt_high", "p_low", "p_high"]
    missing = [k for k in required if k not in trace]
    if missing:
        raise HitSimError(f"trace lacks {', '.join(missing)} needed to render a video")
    try:
        t = np.asarray(trace["t"], dtype=float)
        qpos = np.asarray(trace["qpos"], dtype=float)
        mocap_pos = np.asarray(trace["mocap_pos"], dtype=float)
        mocap_quat = np.asarray(trace["mocap_quat"], dtype=float)
    except (TypeError, ValueError) as exc:
        raise HitSimError(f"trace arrays are not numbers ({exc})") from None
    for key, arr in (("qpos", qpos), ("mocap_pos", mocap_pos), ("mocap_quat", mocap_quat)):
        if arr.shape[0] != t.size:
            raise HitSimError(f"trace '{key}' has {arr.shape[0]} rows, 't' has {t.size}")
    if overlay:
        p_low = np.asarray(trace["p_low"], dtype=float)
        p_high = np.asarray(trace["p_high"], dtype=float)
        low_labels = _labels(trace, "low_labels", p_low.shape[1])
        high_labels = _labels(trace, "high_labels", p_high.shape[1])
        mode = np.asarray(trace["mode"]).astype(int)
        gt_low = np.asarray(trace["gt_low"]).astype(int)
        gt_high = np.asarray(trace["gt_high"]).astype(int)
    for i in frame_indices(t, fps):
        info = None
        if overlay:
            info = OverlayInfo(float(t[i]), int(mode[i]), int(gt_low[i]), int(gt_high[i]),
                               p_low[i], p_high[i], low_labels, high_labels)
        yield FrameState(qpos[i], mocap_pos[i], mocap_quat[i], info)


def _font(size: int) -> Any:
    from PIL import ImageFont

    try:
        return ImageFont.load_default(size=size)
    except TypeError:  # Pillow < 10.1: bitmap font only
        return ImageFont.load_default()


def draw_overlay(frame: np.ndarray, info: OverlayInfo) -> np.ndarray:
    """Draw time, active module, ground truth and probability bars on a frame.

    Args:
        frame: (h, w, 3) uint8 image; not modified.
        info: what to show.

    Returns:
        A new (h, w, 3) uint8 image with a translucent panel at the top left.
    """
    from PIL import Image, ImageDraw

    image = Image.fromarray(frame).convert("RGBA")
    layer = Image.new("RGBA", image.size, (0, 0, 0, 0))
    draw = ImageDraw.Draw(layer)
    height = frame.shape[0]
    size = max(9, height // 30)
    font = _font(size)
    line = size + 3
    bar_len = 6 * size
    label_w = max(int(draw.textlength(s, font=font)) for s in info.low_labels + info.high_labels)
    rows = 4 + len(info.low_labels) + len(info.high_labels)
    panel_w = min(frame.shape[1] - 4, label_w + bar_len + 5 * size)
    panel_h = rows * line + 8
    draw.rectangle((2, 2, 2 + panel_w, 2 + panel_h), fill=(0, 0, 0, 150))

    x0, y = 6, 5
    mode_name = _MODE_NAMES[info.mode] if 0 <= info.mode < 2 else str(info.mode)
    draw.text((x0, y), f"t = {info.t:6.2f} s", font=font, fill=(255, 255, 255, 255))
    y += line
    mode_rgb = _MODE_RGB[info.mode] if 0 <= info.mode < 2 else (200, 200, 200)
    draw.text((x0, y), f"module: {mode_name}", font=font, fill=(*mode_rgb, 255))
    y += line

    def level(title: str, labels: Sequence[str], probs: np.ndarray, gt: int) -> None:
        nonlocal y
        gt_name = labels[gt] if 0 <= gt < len(labels) else "?"
        draw.text((x0, y), f"{title}  truth: {gt_name}", font=font, fill=(255, 255, 255, 255))
        y += line
        best = int(np.argmax(probs)) if probs.size else -1
        for j, name in enumerate(labels):
            colour = (255, 230, 80, 255) if j == gt else (220, 220, 220, 255)
            draw.text((x0 + size, y), name, font=font, fill=colour)
            bx = x0 + size + label_w + size // 2
            p = float(np.clip(probs[j], 0.0, 1.0)) if j < probs.size else 0.0
            draw.rectangle((bx, y + 2, bx + bar_len, y + size), outline=(160, 160, 160, 255))
            fill = (80, 200, 120, 255) if j == best else (120, 160, 220, 255)
            if p > 0.0:
                draw.rectangle((bx, y + 2, bx + int(round(p * bar_len)), y + size), fill=fill)
            draw.text((bx + bar_len + 3, y), f"{p:.2f}", font=font, fill=(255, 255, 255, 255))
            y += line

    level("low ", info.low_labels, np.asarray(info.p_low), info.gt_low)
    level("high", info.high_labels, np.asarray(info.p_high), info.gt_high)
    return np.asarray(Image.alpha_composite(image, layer).convert("RGB"))


def _check_views(model: mujoco.MjModel, views: Sequence[str]) -> None:
    import mujoco

    if not views:
        raise ModelError("no camera views to render: output.views is empty")
    names = [mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_CAMERA, i) for i in range(model.ncam)]
    unknown = [v for v in views if v not in names]
    if unknown:
        raise ModelError(f"camera {unknown[0]!r} does not exist in the model; "
                         f"available cameras: {', '.join(n for n in names if n) or 'none'}")


def render_frames(model: mujoco.MjModel, states: Iterable[FrameState],
                  cfg: OutputConfig | None = None, overlay: bool = True) -> Iterator[np.ndarray]:
    """Render each state from the configured cameras, side by side.

    Args:
        model: the compiled scene.
        states: per frame: qpos (nq,), mocap_pos (nmocap, 3), mocap_quat
            (nmocap, 4) and optionally the overlay information.
        cfg: views, and the size of each view (``width`` x ``height`` px).
        overlay: draw the overlay on states that carry one.

    Yields:
        (height, width * len(views), 3) uint8 frames.
    """
    import mujoco

    cfg = cfg or OutputConfig()
    _check_views(model, cfg.views)
    if model.vis.global_.offwidth < cfg.width or model.vis.global_.offheight < cfg.height:
        # The offscreen buffer bounds the render size; grow it on a copy, leave the caller's model.
        model = _with_offscreen(model, cfg.width, cfg.height)
    data = mujoco.MjData(model)
    renderers = [mujoco.Renderer(model, height=cfg.height, width=cfg.width) for _ in cfg.views]
    try:
        for state in states:
            qpos = np.asarray(state.qpos, dtype=float)
            if qpos.shape != (model.nq,):
                raise ModelError(f"state qpos has shape {qpos.shape}, the model needs ({model.nq},)")
            data.qpos[:] = qpos
            if model.nmocap:
                data.mocap_pos[:] = np.asarray(state.mocap_pos, dtype=float).reshape(model.nmocap, 3)
                data.mocap_quat[:] = np.asarray(state.mocap_quat, dtype=float).reshape(model.nmocap, 4)
            mujoco.mj_forward(model, data)
            images = []
            for renderer, camera in zip(renderers, cfg.views, strict=True):
                renderer.update_scene(data, camera=camera)
                images.append(renderer.render())
            frame = np.concatenate(images, axis=1)
            if overlay and state.overlay is not None:
                frame = draw_overlay(frame, state.overlay)
            yield frame
    finally:
        for renderer in renderers:
            renderer.close()


class ViewRenderer:
    """Renders live ``MjData`` from the configured cameras, side by side (an environment's ``render``).

    The GL backend is ``MUJOCO_GL``'s, or EGL where it is unset (chosen at the first render).
    """

    def __init__(self, model: mujoco.MjModel, cfg: OutputConfig | None = None) -> None:
        import mujoco

        ensure_gl_backend()
        self.cfg = cfg or OutputConfig()
        _check_views(model, self.cfg.views)
        self.model = model
        render_model = model
        if model.vis.global_.offwidth < self.cfg.width or model.vis.global_.offheight < self.cfg.height:
            render_model = _with_offscreen(model, self.cfg.width, self.cfg.height)
        self._renderers = [mujoco.Renderer(render_model, height=self.cfg.height, width=self.cfg.width)
                           for _ in self.cfg.views]

    def render(self, data: mujoco.MjData) -> np.ndarray:
        """(height, width * views, 3) uint8 of ``data`` as it is (no forward pass)."""
        images = []
        for renderer, camera in zip(self._renderers, self.cfg.views, strict=True):
            renderer.update_scene(data, camera=camera)
            images.append(renderer.render())
        return np.concatenate(images, axis=1)

    def close(self) -> None:
        for renderer in self._renderers:
            renderer.close()
        self._renderers = []


def reuse_renderer(renderer: ViewRenderer | None, model: mujoco.MjModel, cfg: OutputConfig) -> ViewRenderer:
    """The renderer that draws ``model`` as ``cfg`` says: ``renderer`` itself where it already does,
    else a new one (``renderer``, if any, closed). The environments' ``render`` keep theirs with it."""
    if renderer is not None and renderer.model is model and renderer.cfg == cfg:
        return renderer
    if renderer is not None:
        renderer.close()
    return ViewRenderer(model, cfg)


def _with_offscreen(model: mujoco.MjModel, width: int, height: int) -> mujoco.MjModel:
    """A copy of the model whose offscreen buffer holds width x height pixels."""
    import copy

    bigger = copy.copy(model)
    bigger.vis.global_.offwidth = max(width, model.vis.global_.offwidth)
    bigger.vis.global_.offheight = max(height, model.vis.global_.offheight)
    return bigger


def _even(frame: np.ndarray) -> np.ndarray:
    """Pad a frame by one edge pixel where a side is odd (yuv420p needs even sizes)."""
    pad_h, pad_w = frame.shape[0] % 2, frame.shape[1] % 2
    if pad_h or pad_w:
        frame = np.pad(frame, ((0, pad_h), (0, pad_w), (0, 0)), mode="edge")
    return frame


# The most a trace.npz may hold, uncompressed (chosen: a 3600 s trial at 30 Hz, the longest a scenario
# allows, takes about 70 MB with the cell's 60-odd qpos and its mocap bodies; four times that).
MAX_TRACE_BYTES = 256 * 2**20
# The arrays a video is rendered from, with their shape past the row (None: any length there) and
# whether they are integer labels. The overlay's arrays are checked where it is drawn.
_TRACE_SHAPES: dict[str, tuple[tuple[int | None, ...], bool]] = {
    "t": ((), False), "qpos": ((None,), False), "mocap_pos": ((None, 3), False), "mocap_quat": ((None, 4), False),
    "mode": ((), True), "gt_low": ((), True), "gt_high": ((), True), "p_low": ((None,), False),
    "p_high": ((None,), False),
}


def _npz_headers(path: Path) -> dict[str, tuple[tuple[int, ...], np.dtype]]:
    """Each array's shape and dtype as an ``.npz`` archive's headers state them, read without its data."""
    headers = {}
    with zipfile.ZipFile(path) as archive:
        for info in archive.infolist():
            name = info.filename.removesuffix(".npy")
            with archive.open(info) as member:
                version = np.lib.format.read_magic(member)
                readers = {(1, 0): np.lib.format.read_array_header_1_0, (2, 0): np.lib.format.read_array_header_2_0}
                if version not in readers:
                    raise ValueError(f"'{name}' has .npy format version {version} (expected 1.0 or 2.0)")
                shape, _, dtype = readers[version](member)
            headers[name] = (tuple(int(n) for n in shape), np.dtype(dtype))
    return headers


def _load_trace(trace: Mapping[str, Any] | str | Path) -> Mapping[str, Any]:
    """A trace's arrays from a ``trace.npz`` path (its headers checked first: numbers, at most
    ``MAX_TRACE_BYTES``), or ``trace`` as given."""
    if not isinstance(trace, (str, Path)):
        return trace
    path = Path(trace)
    if not path.is_file():
        raise HitSimError(f"{path}: trace file not found")

    def refuse(detail: str) -> HitSimError:
        detail = " ".join(detail.split())[:120]
        return HitSimError(f"{path}: not a readable trace.npz ({detail}; expected the trace a run wrote)")

    if not zipfile.is_zipfile(path):
        raise refuse("not an .npz archive")
    try:
        headers = _npz_headers(path)
        size = sum(int(np.prod(shape, dtype=np.float64)) * dtype.itemsize for shape, dtype in headers.values())
        if size > MAX_TRACE_BYTES:
            raise refuse(f"its arrays would take {size / 2**20:.3g} MB, more than {MAX_TRACE_BYTES // 2**20} MB")
        odd = sorted(name for name, (_, dtype) in headers.items() if dtype.hasobject)
        if odd:
            raise refuse(f"'{odd[0]}' holds Python objects")
        with np.load(path, allow_pickle=False) as npz:
            return {k: npz[k] for k in npz.files}
    except HitSimError:
        raise
    except (OSError, ValueError, EOFError, KeyError, TypeError, MemoryError, NotImplementedError, RuntimeError,
            struct.error, zipfile.BadZipFile, zlib.error) as exc:  # what zipfile, zlib and numpy raise on damage
        raise refuse(str(exc) or type(exc).__name__) from None


def check_trace(trace: Mapping[str, Any], model: mujoco.MjModel, *, overlay: bool = True) -> None:
    """Refuse a trace that cannot be rendered on ``model``, before any frame: a missing array, one
    that is not numbers, or one whose shape is not one row per tick of ``t`` with the model's
    sizes (``qpos`` (n, nq), ``mocap_pos`` (n, nmocap, 3), ``mocap_quat`` (n, nmocap, 4)).

    Raises:
        HitSimError: one line naming the array and what was expected.
    """
    sizes = {"qpos": (model.nq,), "mocap_pos": (model.nmocap, 3), "mocap_quat": (model.nmocap, 4)}
    names = ["t", "qpos", "mocap_pos", "mocap_quat"] + (["mode", "gt_low", "gt_high", "p_low", "p_high"] if overlay else [])
    missing = [k for k in names if k not in trace]
    if missing:
        raise HitSimError(f"trace lacks {', '.join(missing)} needed to render a video")
    n = None
    for key in names:
        arr = np.asarray(trace[key])
        tail, integer = _TRACE_SHAPES[key]
        want = sizes.get(key, tail)
        if arr.dtype.kind not in "biuf":
            raise HitSimError(f"trace '{key}' is not numbers (got dtype {arr.dtype}; expected "
                              f"{'integers' if integer else 'floats'})")
        if n is None:
            n = arr.shape[0] if arr.ndim == 1 else -1
            if n < 1:
                raise HitSimError(f"trace 't' must be a non-empty 1-D array (got shape {arr.shape})")
        good = arr.ndim == 1 + len(want) and arr.shape[0] == n
        if good:
            good = all(s >= 1 if w is None else s == w for w, s in zip(want, arr.shape[1:], strict=True))
        if not good:
            shown = ", ".join("k" if w is None else str(w) for w in want)
            raise HitSimError(f"trace '{key}' has shape {arr.shape} (expected ({n}{', ' if want else ''}{shown}): "
                              f"one row per tick of 't')")
        if integer and arr.dtype.kind == "f" and not np.all(np.isfinite(arr) & (arr == np.round(arr))):
            raise HitSimError(f"trace '{key}' holds values that are not whole numbers (expected labels)")
        if not integer and arr.dtype.kind == "f":
            bad = ~np.isfinite(arr.reshape(n, -1)).all(axis=1)
            if bad.any():
                raise HitSimError(f"trace '{key}' holds NaN or inf in {int(bad.sum())} of {n} rows, the first at row "
                                  f"{int(np.argmax(bad))} (expected finite numbers: a diverged trial cannot be drawn)")
    for key, probs in (("low_labels", "p_low"), ("high_labels", "p_high")):
        if overlay and key in trace:
            labels, k = np.asarray(trace[key]), np.asarray(trace[probs]).shape[1]
            if labels.shape != (k,):
                raise HitSimError(f"trace '{key}' has shape {labels.shape} (expected ({k},): a name per column "
                                  f"of '{probs}')")


def check_video_path(out: Path) -> Path:
    """Refuse, before any frame, a video path that cannot be written: not ``.mp4``, an existing
    folder or device, or a place that is not a writable folder. Returns it absolute.

    Raises:
        HitSimError: one line naming the path and what was expected.
    """
    out = Path(os.path.abspath(out))
    if out.suffix.lower() != ".mp4":
        raise HitSimError(f"--out: {out} is not an .mp4 file name (expected a path ending in .mp4)")
    if out.exists() and not out.is_file():
        raise HitSimError(f"--out: {out} exists and is not a file (expected a new .mp4 or a video to replace)")
    parent = out.parent
    while not parent.exists():
        parent = parent.parent
    if not parent.is_dir():
        raise HitSimError(f"--out: {parent} is a file, not a folder (got {out}; expected a path under a folder)")
    if not os.access(parent, os.W_OK | os.X_OK):
        raise HitSimError(f"--out: cannot write into {parent} (got {out}; expected a folder you may write to)")
    return out


def _resolve_model(model_or_scenario: mujoco.MjModel | Scenario) -> mujoco.MjModel:
    import mujoco

    if isinstance(model_or_scenario, mujoco.MjModel):
        return model_or_scenario
    from hit_sim.cell import scene  # imported lazily: the scene module is built elsewhere

    return scene.build_model(model_or_scenario.scene)


def write_video(model_or_scenario: mujoco.MjModel | Scenario,
                trace: Mapping[str, Any] | str | Path, path: str | Path,
                cfg: OutputConfig | None = None, overlay: bool = True) -> Path:
    """Re-render a saved trace into an H.264 mp4 (yuv420p, even sizes).

    Args:
        model_or_scenario: the compiled scene, or a Scenario whose scene is
            built with ``hit_sim.cell.scene.build_model``.
        trace: trace contents or a ``trace.npz`` path (needs ``t``, ``qpos``,
            ``mocap_pos``, ``mocap_quat``; the overlay also reads ``mode``,
            ``gt_*``, ``p_*`` and the labels).
        path: output file; written to a temporary name and moved into place
            when complete, so a failure leaves no half-written video.
        cfg: frame rate, view size and cameras (default: the scenario's
            ``output`` section, else ``OutputConfig()``).
        overlay: draw time, module, truths and probabilities.

    Returns:
        The path written.
    """
    import imageio.v2 as imageio

    if cfg is None:
        cfg = getattr(model_or_scenario, "output", None) or OutputConfig()
    model = _resolve_model(model_or_scenario)
    data = _load_trace(trace)
    out = Path(path)
    out.parent.mkdir(parents=True, exist_ok=True)
    partial = out.with_name(out.stem + ".partial" + out.suffix)
    writer = imageio.get_writer(partial, format="FFMPEG", mode="I", fps=cfg.fps, codec="libx264",
                                pixelformat="yuv420p", macro_block_size=1,
                                ffmpeg_log_level="error", quality=None,
                                output_params=["-crf", "23", "-preset", "veryfast"])
    try:
        for frame in render_frames(model, states_from_trace(data, cfg.fps, overlay), cfg, overlay):
            writer.append_data(_even(frame))
    except BaseException:
        writer.close()
        partial.unlink(missing_ok=True)
        raise
    writer.close()
    os.replace(partial, out)
    return out


def benchmark_render(model: mujoco.MjModel, cfg: OutputConfig | None = None,
                     frames: int = 60) -> dict[str, Any]:
    """Rendering speed for the project benchmark.

    Renders ``frames`` timed frames (after one warm-up frame) of the model's initial state (mocap bodies
    swept a little so each frame differs) with all views and the overlay.

    Returns:
        ``{"render_fps", "frames", "views", "width", "height", "seconds", "backend"}``:
        frames per second of composed (all views) frames at the configured size.
    """
    import mujoco

    if frames < 1:
        raise ConfigError(f"frames must be >= 1, got {frames!r}")
    cfg = cfg or OutputConfig()
    data = mujoco.MjData(model)
    k = 6
    info = OverlayInfo(0.0, 0, 0, 0, np.full(k, 1.0 / k), np.array([0.5, 0.5]),
                       tuple(f"intention_{i}" for i in range(k)), ("coexistence", "cooperation"))

    def states() -> Iterator[FrameState]:
        for i in range(frames + 1):  # the first frame is a warm-up, not timed
            shift = np.array([0.002 * i, 0.0, 0.0])
            yield FrameState(data.qpos.copy(), data.mocap_pos + shift, data.mocap_quat.copy(),
                             info._replace(t=i / cfg.fps))

    iterator = render_frames(model, states(), cfg, overlay=True)
    next(iterator)  # context creation and first upload are not part of the steady rate
    start = time.perf_counter()
    count = 0
    for _ in iterator:
        count += 1
    seconds = time.perf_counter() - start
    return {
        "render_fps": count / seconds if seconds > 0 else float("nan"),
        "frames": count,
        "views": list(cfg.views),
        "width": cfg.width,
        "height": cfg.height,
        "seconds": seconds,
        "backend": os.environ.get("MUJOCO_GL", ""),
    }


def main(argv: Sequence[str] | None = None) -> int:
    """``python -m hit_sim.render RUN_DIR [--out FILE]``: render a finished run's video from its trace.

    Reads ``RUN_DIR/scenario.resolved.yaml`` and ``RUN_DIR/trace.npz``; the physics is not rerun.
    """
    import sys

    from hit_sim.cli import OneLineParser, fail, path_arg
    from hit_sim.errors import HitSimError
    from hit_sim.interrupt import exit_status, quiet_signals, signal_name, stop_on_signals

    parser = OneLineParser(prog="python -m hit_sim.render",
                           description="Render a finished run's trace.npz into a video, offscreen (MUJOCO_GL, or EGL).")
    parser.add_argument("run_dir", type=Path, help="a folder written by python -m hit_sim.run")
    parser.add_argument("--out", type=path_arg, default=None, help="video path (default RUN_DIR/video.mp4)")
    args = parser.parse_args(argv)
    out = args.out or args.run_dir / "video.mp4"
    try:
        with stop_on_signals():
            try:
                from hit_sim.scenario import load_scenario

                scenario_path = args.run_dir / "scenario.resolved.yaml"
                trace_path = args.run_dir / "trace.npz"
                for p in (scenario_path, trace_path):
                    if not p.is_file():
                        raise HitSimError(f"{p}: missing (expected a run folder written by python -m hit_sim.run)")
                out = check_video_path(out)
                scenario = load_scenario(scenario_path, import_plugins=False)  # the scene alone: no plug-in runs
                trace = _load_trace(trace_path)
                model = _resolve_model(scenario)
                try:  # its arrays and its times, before any work
                    check_trace(trace, model)
                    frame_indices(np.asarray(trace["t"], dtype=float), scenario.output.fps)
                except HitSimError as exc:
                    raise HitSimError(f"{trace_path}: {exc}") from None
                ensure_gl_backend()
                out = write_video(model, trace, out, scenario.output)
            except HitSimError as exc:
                return fail(exc, 2)
    except KeyboardInterrupt as exc:
        quiet_signals()
        print(f"hit_sim: interrupted by {signal_name(exc)}; no video written to {out}", file=sys.stderr)
        return exit_status(exc)
    print(f"wrote {out}")
    return 0


if __name__ == "__main__":
    from hit_sim.interrupt import command

    raise SystemExit(command(main))
