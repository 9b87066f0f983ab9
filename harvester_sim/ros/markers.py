"""The section as a visualization_msgs/MarkerArray, for Foxglove's 3D panel and RViz.

Everything is drawn from :func:`harvester_sim.model.geometry.section_geometry`. The two
rigid parts are markers whose ``pose`` is the part's placement and whose points are the
constant body-frame shape, so from one message to the next only poses, the transducer,
the arrow and the label change (cheap to build, and the MCAP log compresses the repeated
shapes to almost nothing). Marker ids are fixed per part and the namespace is the model,
so a viewer updates each marker in place instead of accumulating them.

Drawing plane X-Z of ``frame_id`` (Z up, X downstream, units of b), as in the geometry
module; a section offset along X sets NFOM and NROM side by side.
"""
from __future__ import annotations

import math
import struct

import numpy as np
from builtin_interfaces.msg import Duration, Time
from geometry_msgs.msg import Point, Pose, Quaternion, Vector3
from std_msgs.msg import ColorRGBA
from visualization_msgs.msg import Marker, MarkerArray

from ..logs.cdr import Template
from ..model.geometry import (
    EDGE_COLOUR,
    FLAP_COLOUR,
    FLAP_EDGE_COLOUR,
    MAIN_COLOUR,
    REST_COLOUR,
    Placement,
    label_head,
    label_voltage,
    outline,
    section_geometry,
    voltage_colour,
)
from ..model.parameters import Section
from .messages import stamp_fields

(MAIN_FILL, FLAP_FILL, MAIN_EDGE, FLAP_EDGE, REST_CHORD, ELASTIC_AXIS, HINGE, TRANSDUCER,
 PLUNGE, LABEL) = range(10)
"""Marker ids, the same in every message (namespace = the model)."""
MODEL_SPACING = 3.0
"""X offset (in b) between the sections of NFOM and NROM."""
PEAK_HALF_LIFE = 5.0
"""Simulated seconds over which the voltage colour scale forgets a past peak."""


def model_offsets(models) -> dict[str, tuple[float, float]]:
    """(X, Z) offset of each model's section: side by side, in the given order."""
    return {name: (MODEL_SPACING * i, 0.0) for i, name in enumerate(models)}


def _point(xz) -> Point:
    return Point(x=float(xz[0]), y=0.0, z=float(xz[1]))


def _colour(rgba) -> ColorRGBA:
    r, g, b, *a = rgba
    return ColorRGBA(r=float(r), g=float(g), b=float(b), a=float(a[0]) if a else 1.0)


def _fan(polygon) -> list[Point]:
    """TRIANGLE_LIST points of a convex polygon, fanned from its first vertex."""
    out = []
    for i in range(1, len(polygon) - 1):
        out += [_point(polygon[0]), _point(polygon[i]), _point(polygon[i + 1])]
    return out


def _set_pose(marker: Marker, placement: Placement) -> None:
    qx, qy, qz, qw = placement.quaternion
    marker.pose.position = _point(placement.origin)
    marker.pose.orientation = Quaternion(x=qx, y=qy, z=qz, w=qw)


def _set_position(marker: Marker, xz) -> None:
    marker.pose.position = _point(xz)


class SectionMarkers:
    """The MarkerArray of one model's section, updated in place by :meth:`update`.

    Parameters
    ----------
    model : namespace of the markers (nfom or nrom) and the first word of the label.
    frame_id : header frame of every marker.
    offset : (X, Z) of this section in the drawing plane.
    section : the section geometry (a_h, c); the paper's by default.
    """

    def __init__(self, model: str, *, frame_id: str = "harvester", offset=(0.0, 0.0),
                 section: Section | None = None):
        self.model, self.frame_id, self.offset = model, frame_id, tuple(offset)
        self.section = section or Section()
        self.peak = 0.0
        self._peak_time = None
        shape = outline(self.section.a_h, self.section.c)
        self.markers = {}

        def add(mid, kind, colour, scale=(1.0, 1.0, 1.0), points=()):
            m = Marker(ns=model, id=mid, type=kind, action=Marker.ADD, pose=Pose(),
                       scale=Vector3(x=scale[0], y=scale[1], z=scale[2]), color=_colour(colour),
                       lifetime=Duration(), frame_locked=False, points=list(points))
            m.header.frame_id = frame_id
            m.pose.orientation.w = 1.0
            self.markers[mid] = m
            return m

        add(MAIN_FILL, Marker.TRIANGLE_LIST, MAIN_COLOUR, points=_fan(shape.main))
        add(FLAP_FILL, Marker.TRIANGLE_LIST, FLAP_COLOUR, points=_fan(shape.flap))
        add(MAIN_EDGE, Marker.LINE_STRIP, EDGE_COLOUR, (0.012, 0.0, 0.0),
            [_point(p) for p in shape.main] + [_point(shape.main[0])])
        add(FLAP_EDGE, Marker.LINE_STRIP, FLAP_EDGE_COLOUR, (0.012, 0.0, 0.0),
            [_point(p) for p in shape.flap] + [_point(shape.flap[0])])
        rest = []
        for k in range(10):          # the chord at rest, dashed: the reference of xi = 0
            x0, x1 = -1.0 + 0.2 * k, -0.9 + 0.2 * k
            rest += [_point((self.offset[0] + x0, self.offset[1])),
                     _point((self.offset[0] + x1, self.offset[1]))]
        add(REST_CHORD, Marker.LINE_LIST, REST_COLOUR, (0.006, 0.0, 0.0), rest)
        add(ELASTIC_AXIS, Marker.SPHERE, (0.05, 0.05, 0.05, 1.0), (0.06, 0.06, 0.06))
        add(HINGE, Marker.SPHERE, (0.95, 0.95, 0.95, 1.0), (0.045, 0.045, 0.045))
        add(TRANSDUCER, Marker.LINE_STRIP, (0.6, 0.6, 0.6, 1.0), (0.025, 0.0, 0.0))
        add(PLUNGE, Marker.ARROW, (0.35, 0.35, 0.35, 0.9), (0.012, 0.035, 0.04))
        label = add(LABEL, Marker.TEXT_VIEW_FACING, (0.1, 0.1, 0.1, 1.0), (0.0, 0.0, 0.12))
        _set_position(label, (self.offset[0], self.offset[1] + 1.45))
        self.array = MarkerArray(markers=list(self.markers.values()))
        self._template, self._layout = None, None
        self._head = (None, "")          # (case, the label's lines before v's)

    def _voltage_scale(self, v: float, sim_time_s: float) -> float:
        """The recent peak |v|, forgetting with PEAK_HALF_LIFE of simulated time."""
        if self._peak_time is not None:
            elapsed = max(0.0, sim_time_s - self._peak_time)
            self.peak *= 0.5 ** (elapsed / PEAK_HALF_LIFE)
        self._peak_time = sim_time_s
        self.peak = max(self.peak, abs(v) if math.isfinite(v) else 0.0)
        return self.peak

    def _frame(self, x, case: dict, sim_time_s: float) -> dict:
        """What changes from one frame to the next, at full state ``x``."""
        g = section_geometry(x, case["mounting"], section=self.section, offset=self.offset)
        frame = {"stamp": stamp_fields(sim_time_s), "main": g.main, "flap": g.flap,
                 "plunge": (g.rest_origin, g.main.origin),
                 "transducer": None, "label": self._label(case, g.voltage)}
        if g.polyline is not None:
            scale = self._voltage_scale(g.voltage, sim_time_s)
            frame["transducer"] = (g.polyline, (*voltage_colour(g.voltage, scale), 1.0))
        return frame

    def _label(self, case: dict, v: float) -> str:
        """:func:`~harvester_sim.model.geometry.section_label`, its case lines kept while
        the case is the same."""
        key = (case["u_star"], case["mounting"], case["chi"], case["r"])
        if key != self._head[0]:
            self._head = (key, label_head(self.model, case))
        return self._head[1] + label_voltage(v)

    def _apply(self, frame: dict) -> None:
        """Set the messages' fields to ``frame``."""
        sec, nanosec = frame["stamp"]
        for m in self.array.markers:
            m.header.stamp = Time(sec=sec, nanosec=nanosec)
        m = self.markers
        for mid in (MAIN_FILL, MAIN_EDGE):
            _set_pose(m[mid], frame["main"])
        for mid in (FLAP_FILL, FLAP_EDGE):
            _set_pose(m[mid], frame["flap"])
        _set_position(m[ELASTIC_AXIS], frame["main"].origin)     # the parts' origins
        _set_position(m[HINGE], frame["flap"].origin)
        m[PLUNGE].points = [_point(p) for p in frame["plunge"]]
        transducer = m[TRANSDUCER]
        if frame["transducer"] is None:
            transducer.action, transducer.points = Marker.DELETE, []
        else:
            transducer.action = Marker.ADD
            transducer.points = [_point(p) for p in frame["transducer"][0]]
            transducer.color = _colour(frame["transducer"][1])
        m[LABEL].text = frame["label"]

    def update(self, x, case: dict, sim_time_s: float) -> MarkerArray:
        """The markers at full state ``x`` for ``case`` (u_star, mounting, chi, r),
        stamped ``sim_time_s``; the same MarkerArray object every call."""
        self._apply(self._frame(x, case, sim_time_s))
        return self.array

    def serialized(self, x, case: dict, sim_time_s: float) -> bytes:
        """The CDR bytes of :meth:`update` (``harvester_sim.logs.cdr.serialize`` of it),
        written into the previous frame's bytes while the layout stays (the label's
        length and the transducer's points), otherwise serialised afresh."""
        frame = self._frame(x, case, sim_time_s)
        transducer = frame["transducer"]
        layout = (len(frame["label"].encode()), None if transducer is None
                  else len(transducer[0]))
        if layout != self._layout:
            self._apply(frame)
            self._template, self._layout = Template(self.array), layout
            self._at = _offsets(self._template, len(self.array.markers))
            return self._template.bytes()
        data, at, s = self._template.data, self._at, frame["stamp"]
        for offset in at["stamps"]:
            _STAMP.pack_into(data, offset, *s)
        for mids, placement in (((MAIN_FILL, MAIN_EDGE), frame["main"]),
                                ((FLAP_FILL, FLAP_EDGE), frame["flap"])):
            (px, pz), (qx, qy, qz, qw) = placement.origin, placement.quaternion
            for mid in mids:
                _POSE.pack_into(data, at[mid], px, 0.0, pz, qx, qy, qz, qw)
        for mid, placement in ((ELASTIC_AXIS, frame["main"]), (HINGE, frame["flap"])):
            px, pz = placement.origin
            _POSITION.pack_into(data, at[mid], px, 0.0, pz)
        _pack_points(data, at["plunge"], frame["plunge"])
        if transducer is not None:
            _pack_points(data, at["transducer"], transducer[0])
            _COLOUR.pack_into(data, at["colour"], *transducer[1])
        label = frame["label"].encode()
        data[at["label"]:at["label"] + len(label)] = label
        return self._template.bytes()


_STAMP, _POSE, _POSITION, _COLOUR = (struct.Struct(f) for f in ("<iI", "<7d", "<3d", "<4f"))


def _offsets(template: Template, markers: int) -> dict:
    """Where a frame writes in ``template``: each marker's stamp, the poses and positions
    by marker id, the points of the plunge arrow and the transducer, its colour, the
    label's characters."""
    at = template.at
    out = {"stamps": [at[("markers", i, "header", "stamp", "sec")] for i in range(markers)],
           "plunge": at[("markers", PLUNGE, "points")],
           "transducer": at.get(("markers", TRANSDUCER, "points")),
           "colour": at[("markers", TRANSDUCER, "color", "r")],
           "label": at[("markers", LABEL, "text")] + 4}        # after the length
    for mid in (MAIN_FILL, MAIN_EDGE, FLAP_FILL, FLAP_EDGE, ELASTIC_AXIS, HINGE):
        out[mid] = at[("markers", mid, "pose", "position", "x")]
    return out


def _pack_points(data: bytearray, offset: int, points) -> None:
    """Write the (X, Z) ``points`` (Y = 0) as the Point sequence's elements at ``offset``
    (a few dozen floats: one struct call costs less than building an array of them)."""
    xyz = []
    for x, z in (points.tolist() if isinstance(points, np.ndarray) else points):
        xyz += (x, 0.0, z)
    struct.pack_into(f"<{len(xyz)}d", data, offset, *xyz)
