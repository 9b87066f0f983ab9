"""animate, snapshot: pictures of a run log (the section moving, voltage and pitch beneath)."""
from __future__ import annotations

from ..common import Progress, add_json, emit


def register(sub) -> None:
    p = sub.add_parser("animate", help="animate a run log: the section moving, voltage and "
                       "pitch scrolling beneath (GIF, or MP4 with ffmpeg)")
    p.add_argument("log", metavar="RUN.mcap")
    p.add_argument("--out", required=True, metavar="OUT.gif|OUT.mp4")
    p.add_argument("--from", dest="t_from", type=float, default=None, metavar="S",
                   help="first frame at S seconds of simulated time (default: the first state)")
    p.add_argument("--to", dest="t_to", type=float, default=None, metavar="S",
                   help="last frame at or before S seconds (default: the last state)")
    p.add_argument("--fps", type=float, default=25.0, help="frames per second of video")
    p.add_argument("--speed", type=float, default=1.0,
                   help="simulated seconds per second of video (default 1: real time)")
    p.add_argument("--window", type=float, default=5.0, metavar="S",
                   help="seconds of simulated time in the scrolling traces")
    add_json(p)
    p.set_defaults(func=run_animate)

    p = sub.add_parser("snapshot", help="draw a run log at one instant (PNG)")
    p.add_argument("log", metavar="RUN.mcap")
    p.add_argument("--at", type=float, required=True, metavar="S",
                   help="seconds of simulated time")
    p.add_argument("--out", required=True, metavar="FRAME.png")
    p.add_argument("--window", type=float, default=5.0, metavar="S",
                   help="seconds of simulated time in the traces")
    add_json(p)
    p.set_defaults(func=run_snapshot)


def _check_window(window: float) -> None:
    if not window > 0:
        raise ValueError(f"--window must be > 0, got {window:g}")


def run_animate(args) -> int:
    from ...plots.animation import animate
    _check_window(args.window)
    result = animate(args.log, args.out, t_from=args.t_from, t_to=args.t_to, fps=args.fps,
                     speed=args.speed, window=args.window, progress=Progress("animate"))
    return emit(args, result, lambda: f"{result['out']}: {result['frames']} frames of "
                f"{result['size'][0]}x{result['size'][1]} at {result['fps']:g} fps, simulated "
                f"time {result['from']:.3f} s to {result['to']:.3f} s at speed {result['speed']:g}")


def run_snapshot(args) -> int:
    from ...plots.animation import snapshot
    _check_window(args.window)
    result = snapshot(args.log, args.at, args.out, window=args.window)
    return emit(args, result, lambda: f"{result['out']}: the run at {result['at']:.3f} s "
                f"of simulated time ({result['size'][0]}x{result['size'][1]})")
