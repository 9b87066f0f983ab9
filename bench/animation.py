"""Frame rendering of ``harvester-sim animate``: a frame drawn over the background kept
from the first one (the section artists, the clock and the scrolling trace axes only)
beside a full redraw of the figure (the baseline), in the same run, on a two-model log
marched here (U* = 7, 20 s of simulated time at 50 samples per second)."""
import os
import tempfile
import time
from pathlib import Path

import numpy as np

from harvester_sim.logs.run_data import load_run
from harvester_sim.logs.writer import McapLogger
from harvester_sim.march import initial_state, integrate
from harvester_sim.model import nfom
from harvester_sim.plots.animation import GifWriter, RunFigure
from harvester_sim.reduction import nrom
from harvester_sim.ros import messages

SMOKE = os.environ.get("BENCH_SMOKE") == "1"   # make bench-smoke: tiny sizes, every figure
FRAMES = 4 if SMOKE else 40
OMEGA_ALPHA, U_STAR, DT = 10.0, 7.0, 0.05


def write_log(path: Path) -> None:
    every = 28                                  # 50 samples per simulated second at U* = 7
    step_s = DT / (U_STAR * OMEGA_ALPHA)
    log = McapLogger(path, {"model": "both", "u_star": U_STAR, "mounting": "plunge",
                            "chi": 0.2, "r": 1.0})
    for name, system in (("nfom", nfom(U_STAR)), ("nrom", nrom(U_STAR))):
        _, z = integrate(system, initial_state(system), 28000, DT, every)
        for k, x in enumerate(system.reconstruct(z)):
            t = (k + 1) * every * step_s
            log.write(f"/{name}/state", messages.state(x, None, U_STAR * OMEGA_ALPHA * t, t),
                      messages.sim_ns(t))
    log.close()


def per_frame(render, times) -> float:
    start = time.perf_counter()
    for t in times:
        render(t)
    return (time.perf_counter() - start) / len(times)


def main():
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "run.mcap"
        write_log(path)
        run = load_run(path)
        figure = RunFigure(run, (10.0, 12.0))
        times = 10.0 + 0.04 * np.arange(FRAMES)
        figure.render(times[0])                               # warm up
        fast = per_frame(figure.render, times)

        def full(t):
            figure.draw(t)
            for artist in figure._moving:
                artist.set_animated(False)
            figure.fig.canvas.draw()
            for artist in figure._moving:
                artist.set_animated(True)
        slow = per_frame(full, times)
        writer = GifWriter(Path(tmp) / "run.gif", 25)
        frame = figure.render(times[0])
        gif = per_frame(lambda t: writer.add(frame), times)
        writer.close()
        figure.close()
    print(f"frame of two sections and traces, 960x640, mean of {FRAMES}")
    print(f"  full redraw (baseline)   {1e3 * slow:7.1f} ms")
    print(f"  moving parts only        {1e3 * fast:7.1f} ms   speed-up {slow / fast:4.2f}")
    print(f"  GIF encoding of a frame  {1e3 * gif:7.1f} ms")


if __name__ == "__main__":
    main()
