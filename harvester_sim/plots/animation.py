"""Animations and snapshots of a run log: the section moving, voltage and pitch beneath.

A frame at simulated time t shows each logged model's section (NFOM and NROM side by side
for a ``model: both`` log) at the last logged state at or before t, drawn by
:class:`~harvester_sim.plots.section.SectionArtists` from the shared geometry function,
and beneath it the voltage and the pitch over the last ``window`` seconds, scrolling,
with every accepted parameter change marked. The figure layout is fixed (no automatic
layout between frames), so every frame maps the drawing plane to the same pixels
(:meth:`RunFigure.pixel`).

Frames are written as they are drawn: a GIF through Pillow's GIF encoder, one global
palette, constant memory whatever the length; an MP4 through an ``ffmpeg`` process (a
clear error names GIF when ffmpeg is not installed).
"""
from __future__ import annotations

import math
import shutil
import subprocess
from pathlib import Path

import numpy as np
from matplotlib.patches import Rectangle

from ..logs.run_data import RunData, load_run
from ..model.geometry import (
    FLAP_COLOUR,
    MAIN_COLOUR,
    NEGATIVE,
    POSITIVE,
    section_geometry,
    section_label,
    voltage_colour,
)
from ..model.system import ALPHA, V
from .section import SectionArtists
from .style import NFOM_STYLE, NROM_STYLE, plt

SIZE = (960, 640)
"""Frame size in pixels (even, as H.264 needs)."""
DPI = 100
WINDOW = 5.0
"""Simulated seconds of voltage and pitch shown beneath the section."""
STYLES = {"nfom": NFOM_STYLE, "nrom": NROM_STYLE}


def frame_times(t_from: float, t_to: float, fps: float, speed: float) -> np.ndarray:
    """Simulated times of the frames: every speed / fps seconds from t_from to t_to."""
    if not (fps > 0 and math.isfinite(fps)):
        raise ValueError(f"--fps must be > 0, got {fps:g}")
    if not (speed > 0 and math.isfinite(speed)):
        raise ValueError(f"--speed must be > 0, got {speed:g}")
    if not t_to > t_from:
        raise ValueError(f"--to ({t_to:g} s) must be after --from ({t_from:g} s)")
    step = speed / fps
    n = int(math.floor((t_to - t_from) / step + 1e-9)) + 1
    return t_from + step * np.arange(n)


def _change_label(changes: dict) -> str:
    return ", ".join(f"{'U*' if k == 'u_star' else k} {v:g}" if isinstance(v, float)
                     else f"{k} {v}" for k, v in changes.items())


class RunFigure:
    """The frame figure of a run: sections on top, voltage and pitch traces beneath.

    ``t_range`` is the span the frames will cover: the trace limits and the voltage
    colour scale are set over it once, so nothing rescales between frames.
    """

    def __init__(self, run: RunData, t_range: tuple[float, float], *, window: float = WINDOW,
                 size=SIZE):
        self.run, self.window = run, float(window)
        names = list(run.models)
        width, height = size
        self.fig = plt.figure(figsize=(width / DPI, height / DPI), dpi=DPI)
        self.fig.patch.set_facecolor("white")
        n = len(names)
        left, right, gap = 0.07, 0.98, 0.06
        cell = (right - left - gap * (n - 1)) / n
        self.sections = {}
        for i, name in enumerate(names):
            ax = self.fig.add_axes([left + i * (cell + gap), 0.50, cell, 0.45])
            self.sections[name] = SectionArtists(ax, title=name.upper())
        self.v_ax = self.fig.add_axes([left, 0.27, right - left, 0.15])
        self.a_ax = self.fig.add_axes([left, 0.07, right - left, 0.15], sharex=self.v_ax)
        self.v_ax.set_ylabel("voltage v", fontsize=8)
        self.a_ax.set_ylabel("pitch α [deg]", fontsize=8)
        self.a_ax.set_xlabel("simulated time [s]", fontsize=8)
        for ax in (self.v_ax, self.a_ax):
            ax.tick_params(labelsize=7)
            ax.grid(True, linewidth=0.3, color="0.85")
        self.v_ax.tick_params(labelbottom=False)

        lo, hi = t_range[0] - self.window, t_range[1]
        self.scale, self.lines = {}, {}
        v_span, a_span = [0.0], [0.0]
        for name, m in run.models.items():
            inside = (m["t"] >= lo) & (m["t"] <= hi)
            x = m["x"][inside] if inside.any() else m["x"]
            v = x[:, V] if x.shape[1] > V else np.zeros(len(x))
            self.scale[name] = float(np.max(np.abs(v))) if v.size else 0.0
            v_span.append(float(np.max(np.abs(v), initial=0.0)))
            a_span.append(float(np.degrees(np.max(np.abs(x[:, ALPHA]), initial=0.0))))
            style = {**STYLES[name], "label": name.upper()}
            self.lines[name] = (self.v_ax.plot([], [], gid=f"{name} voltage", **style)[0],
                                self.a_ax.plot([], [], gid=f"{name} pitch", **style)[0])
        for ax, span in ((self.v_ax, max(v_span)), (self.a_ax, max(a_span))):
            limit = 1.1 * span if span > 0 else 1.0
            ax.set_ylim(-limit, limit)
            for when, changes in run.changes:
                ax.axvline(when, color="tab:red", linestyle=":", linewidth=1.0, gid="change")
        for when, changes in run.changes:
            self.v_ax.text(when, 0.97, " " + _change_label(changes), transform=
                           self.v_ax.get_xaxis_transform(), fontsize=7, color="tab:red",
                           va="top", clip_on=True)
        if len(names) > 1:
            self.v_ax.legend(fontsize=7, loc="upper left")
        self.clock = self.fig.text(0.98, 0.985, "", ha="right", va="top", fontsize=9,
                                   family="monospace")
        # the frames redraw only what moves: the section artists, the clock and the trace
        # axes (whose ticks scroll) over a background drawn once
        self._moving = [self.clock] + [a for s in self.sections.values() for a in s.artists]
        for artist in self._moving:
            artist.set_animated(True)
        self.fig.canvas.draw()
        self._background = self.fig.canvas.copy_from_bbox(self.fig.bbox)
        top = self.sections[names[0]].ax.get_tightbbox().y0 - 1     # below the sections
        self._traces_area = Rectangle((0, 0), 1, top / self.fig.bbox.height,
                                      transform=self.fig.transFigure, facecolor="white",
                                      edgecolor="none")
        self._traces_area.set_figure(self.fig)

    def draw(self, t: float) -> None:
        """Set every artist to simulated time ``t``."""
        run = self.run
        case = run.case_at(t)
        for name, artists in self.sections.items():
            m = run.models[name]
            i = run.index_at(name, t)
            g = section_geometry(m["x"][i], case["mounting"])
            artists.update(g, self.scale[name], section_label(name, case, g.voltage))
            lo = int(np.searchsorted(m["t"], t - self.window, side="left"))
            t_win, x_win = m["t"][lo:i + 1], m["x"][lo:i + 1]
            v_line, a_line = self.lines[name]
            v_line.set_data(t_win, x_win[:, V] if x_win.shape[1] > V else 0.0 * t_win)
            a_line.set_data(t_win, np.degrees(x_win[:, ALPHA]))
        self.v_ax.set_xlim(t - self.window, t)
        self.clock.set_text(f"t = {t:9.3f} s")

    def render(self, t: float) -> np.ndarray:
        """The frame at ``t`` as an (H, W, 3) uint8 RGB array."""
        self.draw(t)
        canvas = self.fig.canvas
        renderer = canvas.get_renderer()
        canvas.restore_region(self._background)
        self._traces_area.draw(renderer)
        for ax in (self.v_ax, self.a_ax):
            ax.draw(renderer)
        for artist in self._moving:
            artist.draw(renderer)
        return np.asarray(canvas.buffer_rgba())[..., :3].copy()

    def pixel(self, model: str, xz) -> np.ndarray:
        """Image (column, row) of drawing-plane points (..., 2) in ``model``'s section."""
        ax = self.sections[model].ax
        display = ax.transData.transform(np.asarray(xz, dtype=float).reshape(-1, 2))
        height = self.fig.canvas.get_width_height()[1]
        return np.stack([display[:, 0], height - display[:, 1]], axis=1).reshape(
            np.shape(xz))

    def close(self) -> None:
        """Release the figure."""
        plt.close(self.fig)


# -- writers ------------------------------------------------------------------------------
class GifWriter:
    """Frames to an animated GIF as they come (Pillow's GIF encoder), looping forever.

    The palette is fixed from the first frame plus the colours the drawing can take
    later (the transducer's voltage ramp, the section), so every frame shares it.
    """

    def __init__(self, path, fps: float):
        self.path, self.fps = Path(path), fps
        self._file = None
        self._palette = None
        self.frames = 0

    def _palette_for(self, first):
        from PIL import Image
        ramp = [voltage_colour(v, 1.0) for v in np.linspace(-1.0, 1.0, 64)]
        ramp += [c[:3] for c in (MAIN_COLOUR, FLAP_COLOUR, POSITIVE, NEGATIVE)]
        strip = np.repeat((np.array(ramp) * 255).astype(np.uint8)[None], 8, axis=0)
        probe = np.concatenate([first, np.resize(strip, (8, first.shape[1], 3))])
        return Image.fromarray(probe).quantize(colors=256, method=Image.Quantize.MEDIANCUT,
                                               dither=Image.Dither.NONE)

    def add(self, rgb: np.ndarray) -> None:
        """Append the frame ``rgb`` (h, w, 3)."""
        from PIL import GifImagePlugin, Image

        if self._palette is None:
            self._palette = self._palette_for(rgb)
        frame = Image.fromarray(rgb).quantize(palette=self._palette, dither=Image.Dither.NONE)
        duration = round(1000.0 / self.fps)
        if self._file is None:
            self.path.parent.mkdir(parents=True, exist_ok=True)
            self._file = open(self.path, "wb")
            header, _ = GifImagePlugin.getheader(frame.copy(), info={"loop": 0,
                                                                     "duration": duration})
            self._file.write(b"".join(header))
        self._file.write(b"".join(GifImagePlugin.getdata(frame, duration=duration)))
        self.frames += 1

    def close(self) -> None:
        """Write the GIF trailer and close the file."""
        if self._file is not None:
            self._file.write(b";")           # the GIF trailer
            self._file.close()
            self._file = None


class FfmpegWriter:
    """Frames to an H.264 MP4 through an ``ffmpeg`` process reading raw RGB on stdin."""

    def __init__(self, path, fps: float, size=SIZE):
        self.path, self.fps, self.size = Path(path), fps, size
        self.executable = shutil.which("ffmpeg")
        if self.executable is None:
            raise ValueError(f"writing {self.path.name} needs ffmpeg, which is not installed "
                             f"here (not on PATH); write a GIF instead, e.g. --out "
                             f"{self.path.with_suffix('.gif').name}")
        self._proc = None
        self.frames = 0

    def add(self, rgb: np.ndarray) -> None:
        """Append the frame ``rgb`` (h, w, 3), starting ffmpeg on the first."""
        if self._proc is None:
            self.path.parent.mkdir(parents=True, exist_ok=True)
            h, w = rgb.shape[:2]
            self._proc = subprocess.Popen(
                [self.executable, "-loglevel", "error", "-y", "-f", "rawvideo",
                 "-pix_fmt", "rgb24", "-s", f"{w}x{h}", "-r", f"{self.fps:g}", "-i", "-",
                 "-an", "-c:v", "libx264", "-pix_fmt", "yuv420p", str(self.path)],
                stdin=subprocess.PIPE, stderr=subprocess.PIPE)
        try:
            self._proc.stdin.write(np.ascontiguousarray(rgb, dtype=np.uint8).tobytes())
        except BrokenPipeError:
            self.close()
        self.frames += 1

    def close(self) -> None:
        """Finish the video: close ffmpeg's input and wait for it."""
        if self._proc is None:
            return
        proc, self._proc = self._proc, None
        try:
            proc.stdin.close()
        except BrokenPipeError:
            pass
        err = proc.stderr.read().decode(errors="replace").strip()
        if proc.wait() != 0:
            raise ValueError(f"ffmpeg failed writing {self.path}: "
                             f"{err.splitlines()[-1] if err else f'exit {proc.returncode}'}")


def writer_for(path, fps: float):
    """A GIF or MP4 writer by the suffix of ``path``."""
    suffix = Path(path).suffix.lower()
    if suffix == ".gif":
        return GifWriter(path, fps)
    if suffix == ".mp4":
        return FfmpegWriter(path, fps)
    raise ValueError(f"--out must end in .gif or .mp4, got {Path(path).name!r}")


# -- the two commands ---------------------------------------------------------------------
def _range(run: RunData, t_from, t_to) -> tuple[float, float]:
    first, last = run.span
    t_from = first if t_from is None else float(t_from)
    t_to = last if t_to is None else float(t_to)
    for name, value in (("--from", t_from), ("--to", t_to)):
        if not math.isfinite(value):
            raise ValueError(f"{name} must be a number of seconds, got {value!r}")
    if t_from > last or t_to < first:
        raise ValueError(f"{run.path} holds states from {first:.3f} s to {last:.3f} s of "
                         f"simulated time; nothing between {t_from:g} s and {t_to:g} s")
    return max(t_from, first), min(t_to, last)


def animate(path, out, *, t_from: float | None = None, t_to: float | None = None,
            fps: float = 25.0, speed: float = 1.0, window: float = WINDOW,
            progress=None) -> dict:
    """Write the animation of log ``path`` to ``out`` (.gif or .mp4); ``speed`` simulated
    seconds per second of video. Returns {"out", "frames", "size", "from", "to", "fps"}."""
    writer = writer_for(out, fps)             # fails early: unknown suffix, no ffmpeg
    run = load_run(path)
    lo, hi = _range(run, t_from, t_to)
    times = frame_times(lo, hi, fps, speed)
    figure = RunFigure(run, (lo, hi), window=window)
    try:
        for k, t in enumerate(times):
            writer.add(figure.render(float(t)))
            if progress is not None:
                progress(k + 1, len(times))
    finally:
        writer.close()
        figure.close()
    return {"out": str(out), "frames": int(len(times)), "size": list(SIZE), "from": lo,
            "to": float(times[-1]), "fps": fps, "speed": speed}


def snapshot(path, at: float, out, *, window: float = WINDOW) -> dict:
    """Draw log ``path`` at simulated time ``at`` into the PNG ``out``."""
    from PIL import Image

    if Path(out).suffix.lower() != ".png":
        raise ValueError(f"--out must end in .png, got {Path(out).name!r}")
    run = load_run(path)
    t, _ = _range(run, at, at)
    figure = RunFigure(run, (t, t), window=window)
    try:
        Path(out).parent.mkdir(parents=True, exist_ok=True)
        Image.fromarray(figure.render(t)).save(out, format="PNG")
    finally:
        figure.close()
    return {"out": str(out), "at": t, "size": list(SIZE)}
