"""Animations of the foil and its wake over the last cycle(s) of a run.

:func:`record` runs a case with a :class:`FrameRecorder` as the
simulation's per-step observer: it keeps, for the last ``cycles`` cycles,
snapshots of the body outline, the wake nodes and their point-vortex
strengths (a rolling buffer: the run may stop at any cycle once it is
periodic), and :func:`last_cycles_frames` then keeps the frames of the
run's last whole cycles. :func:`render` draws the snapshots with matplotlib
(Agg, no pyplot) and pipes raw RGB frames to the ffmpeg binary that
imageio-ffmpeg ships (H.264 MP4); when that fails, or the output ends in
``.gif``, it writes a GIF with Pillow instead.

Snapshots can be saved with the result (:func:`save_with_frames`): the
variables ``frame_time`` (frame), ``frame_body_x/y`` (frame, frame_body_node),
``frame_wake_x/y`` and ``frame_wake_gamma`` (frame, frame_wake_node; NaN
past each frame's wake) go beside the usual ones, and
:func:`frames_from_dataset` reads them back.
"""

from __future__ import annotations

import math
import shutil
import subprocess
from collections import deque
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from flexfin.results.result import last_cycles, period
from flexfin.simulation.loop import Simulation

__all__ = ["Frame", "FrameRecorder", "record", "last_cycles_frames", "saved_frames", "render",
           "render_run", "save_with_frames", "frames_from_dataset", "has_frames", "ffmpeg_exe"]


@dataclass
class Frame:
    """One instant: time (s), body nodes (N+1, 2), wake nodes (m, 2) and the
    counterclockwise point-vortex strength at each wake node (m,) [m^2/s];
    the last wake node sits on the trailing edge. ``chord``: the bent chord
    line (n_elements + 1, 2), the leading edge, the hinges and the trailing
    edge [m] (None in frames saved before it was kept)."""

    time: float
    body: np.ndarray
    wake: np.ndarray
    gamma: np.ndarray
    chord: np.ndarray | None = None


class FrameRecorder:
    """An observer for :meth:`flexfin.simulation.loop.Simulation.run` that keeps
    snapshots of the last ``cycles`` cycles, about ``frames_per_cycle`` per
    cycle (every ``stride``-th step)."""

    def __init__(self, steps_per_cycle: int, cycles: int = 1, frames_per_cycle: int | None = 60):
        spc = steps_per_cycle
        per_cycle = spc if not frames_per_cycle else max(1, min(int(frames_per_cycle), spc))
        self.stride = max(1, spc // per_cycle)
        self.cycles = max(1, int(cycles))
        keep = self.cycles * int(math.ceil(spc / self.stride))
        self.frames: deque[Frame] = deque(maxlen=keep)

    def __call__(self, step) -> None:
        if step.n % self.stride:
            return
        wake = step.wake
        m = wake.n_nodes
        body = step.body
        self.frames.append(Frame(time=float(step.t), body=np.array(body.nodes, dtype=float),
                                 wake=np.array(wake.nodes[:m], dtype=float),
                                 gamma=np.array(wake.node_vortices(), dtype=float),
                                 chord=np.vstack([body.chain_points, body.te[None, :]])))


def record(case, cycles: int = 1, frames_per_cycle: int | None = 60, progress=None):
    """Run ``case``; return (Result, frames of its last ``cycles`` cycles)."""
    sim = Simulation(case)
    recorder = FrameRecorder(sim.steps_per_cycle, cycles=cycles, frames_per_cycle=frames_per_cycle)
    result = sim.run(progress, observer=recorder)
    return result, last_cycles_frames(list(recorder.frames), result.dataset, cycles)


def last_cycles_frames(frames: list[Frame], ds, cycles: int = 1) -> list[Frame]:
    """The frames within the last ``cycles`` whole cycles of the run ``ds``
    (:func:`flexfin.results.result.last_cycles`; half a step of slack); all of
    them if that would leave none."""
    times = ds["time"].values
    if not frames or times.size == 0:
        return frames
    half_step = 0.5 * (times[1] - times[0]) if times.size > 1 else 0.0
    start = times[last_cycles(ds, cycles)][0] - half_step
    return [f for f in frames if f.time >= start] or frames


def saved_frames(ds, cycles: int = 1) -> list[Frame]:
    """The frames saved in ``ds`` (:func:`save_with_frames`) within its
    run's last ``cycles`` cycles."""
    return last_cycles_frames(frames_from_dataset(ds), ds, cycles)


# --------------------------------------------------------------------------
# NetCDF round trip
# --------------------------------------------------------------------------

def save_with_frames(result, frames: list[Frame], path) -> Path:
    """Write the result with the snapshots (see the module docstring)."""
    from flexfin.results.result import Result

    n = len(frames)
    chords = [f.chord for f in frames if f.chord is not None]
    if len(chords) == n and n:
        chord = np.stack(chords)  # the chain's joints: the same count every frame
        extra = {"frame_chord_x": (("frame", "frame_chord_node"), chord[..., 0],
                                   {"units": "m", "long_name": "bent chord line x: LE, hinges, TE"}),
                 "frame_chord_y": (("frame", "frame_chord_node"), chord[..., 1],
                                   {"units": "m", "long_name": "bent chord line y: LE, hinges, TE"})}
    else:
        extra = {}
    nb = max((f.body.shape[0] for f in frames), default=0)
    nw = max((f.wake.shape[0] for f in frames), default=0)
    body = np.full((n, nb, 2), np.nan)
    wake = np.full((n, nw, 2), np.nan)
    gamma = np.full((n, nw), np.nan)
    for i, f in enumerate(frames):
        body[i, :f.body.shape[0]] = f.body
        wake[i, :f.wake.shape[0]] = f.wake
        gamma[i, :f.gamma.shape[0]] = f.gamma
    ds = result.dataset.assign(
        frame_time=("frame", np.array([f.time for f in frames]),
                    {"units": "s", "long_name": "time of the animation frame"}),
        frame_body_x=(("frame", "frame_body_node"), body[..., 0],
                      {"units": "m", "long_name": "body outline x of the frame"}),
        frame_body_y=(("frame", "frame_body_node"), body[..., 1],
                      {"units": "m", "long_name": "body outline y of the frame"}),
        frame_wake_x=(("frame", "frame_wake_node"), wake[..., 0],
                      {"units": "m", "long_name": "wake node x of the frame"}),
        frame_wake_y=(("frame", "frame_wake_node"), wake[..., 1],
                      {"units": "m", "long_name": "wake node y of the frame"}),
        frame_wake_gamma=(("frame", "frame_wake_node"), gamma,
                          {"units": "m^2/s", "long_name": "point-vortex strength (ccw)"}),
        **extra,
    )
    return Result(metrics=result.metrics, info=result.info, dataset=ds).to_netcdf(path)


def has_frames(ds) -> bool:
    return "frame_time" in ds and ds.sizes.get("frame", 0) > 0


def frames_from_dataset(ds) -> list[Frame]:
    """The snapshots saved by :func:`save_with_frames`."""
    frames = []
    for i in range(ds.sizes["frame"]):
        bx, by = ds["frame_body_x"].values[i], ds["frame_body_y"].values[i]
        wx, wy = ds["frame_wake_x"].values[i], ds["frame_wake_y"].values[i]
        g = ds["frame_wake_gamma"].values[i]
        b_ok, w_ok = np.isfinite(bx), np.isfinite(wx)
        chord = (np.column_stack([ds["frame_chord_x"].values[i], ds["frame_chord_y"].values[i]])
                 if "frame_chord_x" in ds else None)
        frames.append(Frame(time=float(ds["frame_time"].values[i]),
                            body=np.column_stack([bx[b_ok], by[b_ok]]),
                            wake=np.column_stack([wx[w_ok], wy[w_ok]]), gamma=g[w_ok],
                            chord=chord))
    return frames


# --------------------------------------------------------------------------
# Rendering
# --------------------------------------------------------------------------

def ffmpeg_exe() -> str | None:
    """The ffmpeg binary of imageio-ffmpeg, else one on PATH, else None."""
    try:
        import imageio_ffmpeg

        return imageio_ffmpeg.get_ffmpeg_exe()
    except Exception:  # not installed, or no binary for this platform
        return shutil.which("ffmpeg")


class _Renderer:
    """One figure whose artists are updated frame by frame."""

    def __init__(self, frames: list[Frame], chord: float, period: float | None,
                 height=4.8, dpi=100, title: str = "", speed: float | None = None):
        from matplotlib.backends.backend_agg import FigureCanvasAgg
        from matplotlib.colors import Normalize
        from matplotlib.figure import Figure

        from flexfin.plots.common import (
            GAMMA_LABEL,
            GAMMA_LABEL_DIMENSIONAL,
            fit_suptitle,
            gamma_scale,
        )

        self.frames, self.chord, self.period = frames, chord, period
        # Colours: Gamma / (U c), dimensionless like the axes (m^2/s when U
        # is unknown).
        self.gamma_scale = gamma_scale(speed, chord) or 1.0
        gamma_label = GAMMA_LABEL if gamma_scale(speed, chord) else GAMMA_LABEL_DIMENSIONAL
        # Fixed limits and colour scale over all frames; the figure's shape
        # follows the extent of the wake (at most 12 chords are shown).
        xs = np.concatenate([np.r_[f.body[:, 0], f.wake[:, 0]] for f in frames]) / chord
        ys = np.concatenate([np.r_[f.body[:, 1], f.wake[:, 1]] for f in frames]) / chord
        x_le = min(float(np.min(f.body[:, 0])) for f in frames) / chord
        x_max = min(float(np.max(xs)), x_le + 12.0)
        pad = 0.15
        half = max(float(np.max(np.abs(ys))), 0.3) + pad
        span = (x_max - x_le + 2 * pad) / (2 * half)
        width = float(np.clip(0.8 * height * span + 2.0, 6.0, 16.0))
        self.fig = Figure(figsize=(width, height), dpi=dpi, layout="constrained")
        self.canvas = FigureCanvasAgg(self.fig)
        ax = self.fig.subplots()
        self.ax = ax
        ax.set_xlim(x_le - pad, x_max + pad)
        ax.set_ylim(-half, half)
        ax.set_aspect("equal", adjustable="box")
        ax.set_xlabel("$x/c$")
        ax.set_ylabel("$y/c$")
        free = [f.gamma[:-1] / self.gamma_scale for f in frames if f.gamma.size > 1]
        gam = np.abs(np.concatenate(free)) if free else np.zeros(1)
        limit = float(np.percentile(gam, 98)) if gam.size else 0.0
        norm = Normalize(-limit, limit) if limit > 0 else Normalize(-1.0, 1.0)
        self.limit = limit if limit > 0 else 1.0
        self.line, = ax.plot([], [], color="0.6", linewidth=0.5, zorder=1)
        self.points = ax.scatter(np.zeros(1), np.zeros(1), c=np.zeros(1), cmap="RdBu_r",
                                 norm=norm, s=9, linewidths=0, zorder=2)
        # A flexible foil: its bent chord line (hinges as dots) over the
        # driven element's line extended to the TE (dashed), the bending
        # between them.
        self.flexible = all(f.chord is not None and f.chord.shape[0] > 2 for f in frames)
        self.driven_line, = ax.plot([], [], "--", color="tab:orange", linewidth=0.8, zorder=4)
        self.chord_line, = ax.plot([], [], "-o", color="tab:orange", linewidth=1.0,
                                   markersize=2.5, zorder=4)
        if self.flexible:
            self.chord_line.set_label("bent chord line (dots: hinges)")
            self.driven_line.set_label("driven element's line, extended")
            ax.legend(loc="upper left", fontsize=7, framealpha=0.8)
        self.fig.colorbar(self.points, ax=ax, shrink=0.8, pad=0.02, extend="both",
                          label=gamma_label)
        self.body = ax.fill(frames[0].body[:, 0] / chord, frames[0].body[:, 1] / chord,
                            color="0.25", edgecolor="black", linewidth=0.6, zorder=3)[0]
        # The case's name and metrics stay (wrapped to the figure's width:
        # a long line would be cut at its edges); the axes' title gives the
        # frame's time.
        if title:
            fit_suptitle(self.fig, title, fontsize=10)
        self.label = ax.set_title("", fontsize=10)

    def draw(self, i: int) -> np.ndarray:
        f, c = self.frames[i], self.chord
        self.body.set_xy(f.body / c)
        from flexfin.plots.run import _sheet_with_gaps

        self.line.set_data(*_sheet_with_gaps(f.wake[:, 0] / c, f.wake[:, 1] / c))
        # The TE node's vortex is no free vortex (Kutta condition): not drawn.
        pts = f.wake[:-1] / c if f.wake.shape[0] > 1 else np.empty((0, 2))
        gamma = f.gamma[:-1] / self.gamma_scale if f.gamma.size > 1 else np.empty(0)
        self.points.set_offsets(pts)
        self.points.set_array(gamma)
        self.points.set_sizes(2.0 + 14.0 * np.clip(np.abs(gamma) / self.limit, 0.0, 1.0))
        when = f"$t/T$ = {f.time / self.period:.3f}" if self.period else f"$t$ = {f.time:.4g} s"
        deflection = self._draw_chord(f) if self.flexible else math.nan
        if math.isfinite(deflection):
            when += f",  TE deflection $w/c$ = {deflection / c:+.3f}"
        self.label.set_text(when)
        self.canvas.draw()
        rgba = np.asarray(self.canvas.buffer_rgba())
        h, w = rgba.shape[:2]
        return np.ascontiguousarray(rgba[: h - h % 2, : w - w % 2, :3])  # even size for yuv420p

    def _draw_chord(self, f: Frame) -> float:
        """Draw the bent chord line and the driven element's line; return the
        TE's deflection w [m], its distance from that line (flexfin.structure.bending)."""
        c, p = self.chord, f.chord
        self.chord_line.set_data(p[:, 0] / c, p[:, 1] / c)
        # The driven element: LE to the first hinge (a zero-length one, a
        # spring at the LE, has no line: then the LE's pitch is unknown here).
        along = p[1] - p[0]
        length = float(np.hypot(*along))
        if length <= 1e-12 * c:
            self.driven_line.set_data([], [])
            return math.nan
        unit = along / length
        tip = p[0] + unit * float(np.sum(np.hypot(*np.diff(p, axis=0).T)))
        self.driven_line.set_data([p[0, 0] / c, tip[0] / c], [p[0, 1] / c, tip[1] / c])
        te = p[-1] - p[0]
        return float(unit[0] * te[1] - unit[1] * te[0])


def _write_mp4(renderer: _Renderer, n: int, path: Path, fps: float) -> None:
    exe = ffmpeg_exe()
    if exe is None:
        raise RuntimeError("no ffmpeg binary (imageio-ffmpeg is not installed)")
    first = renderer.draw(0)
    h, w = first.shape[:2]
    cmd = [exe, "-y", "-loglevel", "error", "-f", "rawvideo", "-vcodec", "rawvideo",
           "-pix_fmt", "rgb24", "-s", f"{w}x{h}", "-r", f"{fps:g}", "-i", "-", "-an",
           "-vcodec", "libx264", "-pix_fmt", "yuv420p", "-movflags", "+faststart", str(path)]
    proc = subprocess.Popen(cmd, stdin=subprocess.PIPE, stdout=subprocess.DEVNULL,
                            stderr=subprocess.PIPE)
    try:
        proc.stdin.write(first.tobytes())
        for i in range(1, n):
            proc.stdin.write(renderer.draw(i).tobytes())
        proc.stdin.close()
    except BrokenPipeError:
        pass
    err = proc.stderr.read().decode(errors="replace")
    if proc.wait() != 0 or not path.is_file() or path.stat().st_size == 0:
        raise RuntimeError(f"ffmpeg failed: {err.strip()[-500:] or 'no output'}")


def _write_gif(renderer: _Renderer, n: int, path: Path, fps: float) -> None:
    from PIL import Image

    images = [Image.fromarray(renderer.draw(i)).quantize(colors=128) for i in range(n)]
    images[0].save(path, save_all=True, append_images=images[1:],
                   duration=max(int(round(1000.0 / fps)), 20), loop=0)


def render(frames: list[Frame], path, *, chord: float, period: float | None = None,
           fps: float = 30.0, title: str = "", log=None, speed: float | None = None) -> Path:
    """Write the frames as MP4 (ffmpeg) or GIF; return the file written.

    ``speed``: the free stream U (m/s); given, the vortices are coloured by
    Gamma / (U c), else by Gamma in m^2/s.

    A ``.gif`` path gives a GIF. Otherwise an MP4 is tried; if ffmpeg fails,
    a GIF is written beside it (same name, ``.gif``) and ``log`` is told why.
    """
    if not frames:
        raise ValueError("no frames to render")
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    renderer = _Renderer(frames, chord, period, title=title, speed=speed)
    n = len(frames)
    if path.suffix.lower() == ".gif":
        _write_gif(renderer, n, path, fps)
        return path
    try:
        _write_mp4(renderer, n, path, fps)
        return path
    except (OSError, RuntimeError) as err:
        gif = path.with_suffix(".gif")
        if log is not None:
            log(f"MP4 failed ({err}); writing {gif} instead")
        path.unlink(missing_ok=True)
        _write_gif(renderer, n, gif, fps)
        return gif


def render_run(result, frames: list[Frame], path, *, name: str, fps: float = 30.0,
               log=None) -> Path:
    """:func:`render` the frames of ``result``'s run, titled with ``name``
    and, when known, its Ct and eta; return the file written."""
    ds, metrics = result.dataset, result.metrics
    title = name
    if metrics.get("Ct") is not None and math.isfinite(metrics.get("Ct", math.nan)):
        title = (f"{name}: $C_t$ = {metrics['Ct']:.3g}, "
                 rf"$\eta$ = {metrics.get('eta', math.nan):.3g}")
    return render(frames, path, chord=float(ds.attrs.get("chord", 1.0)), period=period(ds),
                  fps=fps, title=title, log=log, speed=ds.attrs.get("speed"))
