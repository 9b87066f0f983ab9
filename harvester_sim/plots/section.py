"""The section drawn on a matplotlib axes, from :func:`harvester_sim.model.geometry.section_geometry`.

:class:`SectionArtists` creates the artists once and moves them on every
:meth:`~SectionArtists.update`, so an animation redraws without rebuilding the axes.
The axes show the drawing plane (X downstream to the right, Z up, units of b) at equal
scale: a positive xi moves the section down.
"""
from __future__ import annotations

from matplotlib.patches import Polygon

from ..model.geometry import (
    EDGE_COLOUR,
    FLAP_COLOUR,
    FLAP_EDGE_COLOUR,
    MAIN_COLOUR,
    PLUNGE_ANCHOR,
    REST_COLOUR,
    SectionGeometry,
    voltage_colour,
)

X_LIMITS = (-1.35, 1.35)
Z_LIMITS = (-0.75, PLUNGE_ANCHOR + 0.15)


class SectionArtists:
    """The artists of one section on ``ax`` (limits, aspect and labels set here)."""

    def __init__(self, ax, title: str = ""):
        self.ax = ax
        ax.set_xlim(*X_LIMITS)
        ax.set_ylim(*Z_LIMITS)
        ax.set_aspect("equal", adjustable="box")
        ax.set_xlabel("x / b (flow →)", fontsize=7, labelpad=1)
        ax.set_ylabel("z / b (up; ξ > 0 is down)", fontsize=7, labelpad=1)
        ax.tick_params(labelsize=7)
        if title:
            ax.set_title(title, fontsize=10, loc="left")
        ax.plot([-1.0, 1.0], [0.0, 0.0], linestyle="--", linewidth=0.8, color=REST_COLOUR,
                gid="rest chord")
        # round joins: a sharp trailing edge is drawn at its vertex, not beyond (miter)
        self.main = ax.add_patch(Polygon([[0, 0]], closed=True, facecolor=MAIN_COLOUR,
                                         edgecolor=EDGE_COLOUR, linewidth=1.0, joinstyle="round",
                                         gid="main"))
        self.flap = ax.add_patch(Polygon([[0, 0]], closed=True, facecolor=FLAP_COLOUR,
                                         edgecolor=FLAP_EDGE_COLOUR, linewidth=1.0,
                                         joinstyle="round", gid="flap"))
        self.transducer, = ax.plot([], [], linewidth=2.2, solid_capstyle="round",
                                   gid="transducer")
        self.plunge, = ax.plot([], [], linewidth=1.0, color="0.35", marker="", gid="plunge")
        self.elastic_axis, = ax.plot([], [], marker="o", markersize=5, color="black",
                                     linestyle="none", gid="elastic axis")
        self.hinge, = ax.plot([], [], marker="o", markersize=4, markerfacecolor="white",
                              markeredgecolor="black", linestyle="none", gid="hinge")
        self.text = ax.text(0.02, 0.03, "", transform=ax.transAxes, fontsize=8, va="bottom",
                            family="monospace")
        self.artists = (self.main, self.flap, self.transducer, self.plunge, self.elastic_axis,
                        self.hinge, self.text)
        """What :meth:`update` moves (the rest of the axes stays as drawn)."""

    def update(self, g: SectionGeometry, voltage_scale: float, text: str = "") -> None:
        """Place every artist at the geometry ``g``; the transducer coloured by its
        voltage relative to ``voltage_scale``."""
        self.main.set_xy(g.main_outline)
        self.flap.set_xy(g.flap_outline)
        if g.transducer is None:
            self.transducer.set_data([], [])
        else:
            self.transducer.set_data(g.transducer[:, 0], g.transducer[:, 1])
            self.transducer.set_color(voltage_colour(g.voltage, voltage_scale))
        self.plunge.set_data([g.rest_elastic_axis[0], g.elastic_axis[0]],
                             [g.rest_elastic_axis[1], g.elastic_axis[1]])
        self.elastic_axis.set_data([g.elastic_axis[0]], [g.elastic_axis[1]])
        self.hinge.set_data([g.hinge[0]], [g.hinge[1]])
        self.text.set_text(text)
