"""The section as it is drawn: a NACA 0012 outline of chord 2b placed by the state.

One pure function, :func:`section_geometry`, turns a state (xi, alpha, delta, ..., v) and
the transducer mounting into everything a drawing needs; the ROS markers, the animation
and any plot all draw from it, so they cannot disagree.

Drawing plane, in units of the semi-chord b (b = 1): X along the chord towards the
trailing edge (the flow direction), Z up, Y the span; at rest the chord lies on Z = 0 with
mid-chord at X = 0. The kinematics follow doc/model.md section 1:

* xi = h/b is positive **down**: the elastic axis (x/b = a) sits at (a, -xi);
* alpha is positive nose up: the main part turns by alpha about the elastic axis, so the
  leading edge rises;
* delta is positive trailing edge down: the flap turns by alpha + delta about the hinge
  (x/b = c), which is carried by the main part.

A nose-up turn by theta maps a body vector (px, pz) to
(px cos theta + pz sin theta, -px sin theta + pz cos theta), i.e. a right-handed rotation
by +theta about the +Y axis (quaternion (0, sin theta/2, 0, cos theta/2)). The angles are
drawn exactly (no small-angle approximation): the picture is of the state, not of the
linearised aerodynamics.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from functools import cached_property, lru_cache

import numpy as np

from .parameters import MOUNTINGS, Section
from .system import ALPHA, DELTA, XI, V

THICKNESS = 0.12
"""NACA 0012: maximum thickness 12 % of the chord."""
SURFACE_POINTS = 12
"""Points per surface of the main part (the flap gets half, at least 4): enough for a
smooth outline at display sizes, few enough to keep the markers small."""
PLUNGE_ANCHOR = 1.0
"""Height (in b) above the rest chord of the fixed end of the plunge transducer."""
COIL_RADII = (0.05, 0.16)
"""Inner and outer radius (in b) of the torsional transducer coil of pitch and flap."""
COIL_TURNS = 2.0
# the colours every drawing of the section uses (RGBA in [0, 1])
MAIN_COLOUR = (0.74, 0.78, 0.84, 1.0)
FLAP_COLOUR = (0.95, 0.62, 0.22, 1.0)
EDGE_COLOUR = (0.15, 0.17, 0.20, 1.0)
FLAP_EDGE_COLOUR = (0.55, 0.30, 0.05, 1.0)
REST_COLOUR = (0.55, 0.55, 0.55, 0.8)
NEUTRAL = (0.62, 0.62, 0.62)
POSITIVE = (0.86, 0.12, 0.10)
NEGATIVE = (0.10, 0.32, 0.90)


def rotate(points, angle: float) -> np.ndarray:
    """Body vectors (..., 2) turned nose up by ``angle`` (see the module docstring)."""
    p = np.asarray(points, dtype=float)
    c, s = math.cos(angle), math.sin(angle)
    return np.stack([c * p[..., 0] + s * p[..., 1], -s * p[..., 0] + c * p[..., 1]], axis=-1)


@dataclass(frozen=True)
class Placement:
    """A rigid placement in the drawing plane: body origin at ``origin`` (X, Z), body
    axes turned nose up by ``angle`` [rad]."""

    origin: tuple[float, float]
    angle: float

    def apply(self, body_points) -> np.ndarray:
        """Body-frame points (..., 2) to drawing-plane points."""
        return rotate(body_points, self.angle) + np.asarray(self.origin, dtype=float)

    def point(self, px: float, pz: float) -> tuple[float, float]:
        """One body-frame point to the drawing plane: :meth:`apply` in float arithmetic
        (the same operations, so the same bits), for the per-frame path."""
        c, s = math.cos(self.angle), math.sin(self.angle)
        return (c * px + s * pz + self.origin[0], -s * px + c * pz + self.origin[1])

    @property
    def quaternion(self) -> tuple[float, float, float, float]:
        """(x, y, z, w) of the rotation about +Y, for a 3D pose."""
        return (0.0, math.sin(0.5 * self.angle), 0.0, math.cos(0.5 * self.angle))


def half_thickness(s, thickness: float = THICKNESS) -> np.ndarray:
    """NACA 00xx half-thickness per unit chord at chord fraction ``s`` in [0, 1], with
    the closed trailing edge (-0.1036 s^4): the outline ends in one point."""
    s = np.asarray(s, dtype=float)
    return 5.0 * thickness * (0.2969 * np.sqrt(s) - 0.1260 * s - 0.3516 * s ** 2
                              + 0.2843 * s ** 3 - 0.1036 * s ** 4)


def _surface(x0: float, x1: float, n: int) -> np.ndarray:
    """n chord stations from x0 to x1 (x/b), clustered at both ends (cosine spacing);
    the ends exactly x0 and x1."""
    x = x0 + (x1 - x0) * 0.5 * (1.0 - np.cos(np.linspace(0.0, math.pi, n)))
    x[0], x[-1] = x0, x1
    return x


def _closed_part(x0: float, x1: float, n: int) -> np.ndarray:
    """Outline of the part of the aerofoil between x0 and x1: the upper surface from x0
    to x1, then the lower surface back (first point not repeated), in (x, z)."""
    x = _surface(x0, x1, n)
    z = 2.0 * half_thickness(0.5 * (x + 1.0))        # chord 2b: z/b = 2 * y_t(s)
    z[x >= 1.0] = 0.0                                  # the closed trailing edge, exactly
    upper = np.stack([x, z], axis=1)
    lower = np.stack([x[::-1], -z[::-1]], axis=1)
    if z[-1] == 0.0:                                   # a sharp end is one point
        lower = lower[1:]
    if z[0] == 0.0:
        lower = lower[:-1]
    return np.concatenate([upper, lower])


@dataclass(frozen=True)
class Outline:
    """The two rigid parts in their own frames: ``main`` relative to the elastic axis
    (index 0 is the leading edge), ``flap`` relative to the hinge (the trailing edge is
    the vertex ``flap_tip``). Polygons, not closed (the last vertex joins the first)."""

    main: np.ndarray
    flap: np.ndarray
    flap_tip: int


@lru_cache(maxsize=8)
def outline(a: float = -0.5, c: float = 0.5, points: int = SURFACE_POINTS) -> Outline:
    """Body-frame outlines of the main part (leading edge to hinge) and the flap (hinge
    to trailing edge) for the elastic axis ``a`` and hinge ``c`` (x/b from mid-chord)."""
    main = _closed_part(-1.0, c, points) - (a, 0.0)
    flap_points = max(4, points // 2)
    flap = _closed_part(c, 1.0, flap_points) - (c, 0.0)
    for part in (main, flap):
        part.setflags(write=False)
    return Outline(main=main, flap=flap, flap_tip=flap_points - 1)


@dataclass(frozen=True)
class SectionGeometry:
    """Everything needed to draw the section at one state (drawing-plane coordinates).

    ``main`` and ``flap`` are the placements of the two rigid parts (origins at the
    elastic axis and at the hinge); ``rest_origin`` the elastic axis at rest;
    ``polyline`` the (X, Z) points of the transducer on its degree of freedom (None
    without one), from its fixed end to its moving end; ``voltage`` its v. The points as
    arrays (``elastic_axis``, ``hinge``, ``rest_elastic_axis``, ``transducer``), the placed
    polygons of ``shape`` (``main_outline``, ``flap_outline``) and the leading and trailing
    edges are computed when first read: the markers draw from the floats, and the
    body-frame shape at the placement.
    """

    main: Placement
    flap: Placement
    rest_origin: tuple[float, float]
    shape: Outline
    polyline: list | np.ndarray | None
    mounting: str
    voltage: float
    xi: float
    alpha: float
    delta: float

    @cached_property
    def elastic_axis(self) -> np.ndarray:
        """The elastic axis (the main part's origin)."""
        return np.array(self.main.origin)

    @cached_property
    def hinge(self) -> np.ndarray:
        """The hinge (the flap's origin)."""
        return np.array(self.flap.origin)

    @cached_property
    def rest_elastic_axis(self) -> np.ndarray:
        """The elastic axis at rest."""
        return np.array(self.rest_origin)

    @cached_property
    def transducer(self) -> np.ndarray | None:
        """The transducer's polyline (n, 2), None without one."""
        return None if self.polyline is None else np.asarray(self.polyline, dtype=float)

    @cached_property
    def leading_edge(self) -> np.ndarray:
        """The leading edge (vertex 0 of the main part's outline)."""
        return self.main.apply(self.shape.main[0])

    @cached_property
    def trailing_edge(self) -> np.ndarray:
        """The trailing edge (vertex ``flap_tip`` of the flap's outline)."""
        return self.flap.apply(self.shape.flap[self.shape.flap_tip])

    @cached_property
    def main_outline(self) -> np.ndarray:
        """The main part's placed polygon."""
        return self.main.apply(self.shape.main)

    @cached_property
    def flap_outline(self) -> np.ndarray:
        """The flap's placed polygon."""
        return self.flap.apply(self.shape.flap)


@lru_cache(maxsize=4)
def _zigzag_stations(coils: int, width: float) -> tuple[tuple[float, float], ...]:
    """The zigzag's (fraction along the axis, offset across it) pairs (constant per shape)."""
    k = np.arange(1, 2 * coils)
    return tuple(zip((0.15 + 0.70 * k / (2 * coils)).tolist(),
                     (np.where(k % 2, 1.0, -1.0) * width).tolist()))


def _zigzag(start, end, coils: int = 6, width: float = 0.07) -> list[tuple[float, float]]:
    """A spring drawn from ``start`` to ``end`` ((X, Z) pairs): straight leads of 15 %
    and ``coils`` zigzags between them, ``width`` to each side. Worked point by point in
    floats: for fifteen points that costs less than array operations."""
    (sx, sz), (ex, ez) = start, end
    ax, az = ex - sx, ez - sz
    length = math.hypot(ax, az)
    along = (ax / length, az / length) if length > 0 else (0.0, -1.0)
    cx, cz = -along[1], along[0]
    points = [(sx, sz), (sx + 0.15 * ax, sz + 0.15 * az)]
    points += [(sx + f * ax + side * cx, sz + f * az + side * cz)
               for f, side in _zigzag_stations(coils, width)]
    points += [(sx + 0.85 * ax, sz + 0.85 * az), (ex, ez)]
    return points


def _coil(centre: np.ndarray, fixed_angle: float, moving_angle: float, n: int = 40) -> np.ndarray:
    """A torsional coil about ``centre``: its outer end turned by ``fixed_angle`` (the
    part that holds it), its inner end by ``moving_angle`` (the part it twists with),
    the turns in between by the linear share of the twist; from outer to inner end."""
    u = np.linspace(0.0, 1.0, n)                   # 0 at the outer end, 1 at the inner
    radius = COIL_RADII[1] + (COIL_RADII[0] - COIL_RADII[1]) * u
    phase = 2.0 * math.pi * COIL_TURNS * u
    twist = fixed_angle + (moving_angle - fixed_angle) * u
    body = np.stack([radius * np.cos(phase), radius * np.sin(phase)], axis=1)
    c, s = np.cos(twist), np.sin(twist)
    turned = np.stack([c * body[:, 0] + s * body[:, 1], -s * body[:, 0] + c * body[:, 1]], axis=1)
    return centre + turned


def _floats(x) -> list:
    """The entries of state ``x`` as floats: one call for a float array (a frame's path
    runs cold, where every numpy call costs tens of microseconds)."""
    if isinstance(x, np.ndarray) and x.ndim == 1 and x.dtype.char == "d":
        return x.tolist()
    return np.asarray(x, dtype=float).ravel().tolist()


def section_geometry(x, mounting: str = "plunge", *, section: Section | None = None,
                     offset=(0.0, 0.0)) -> SectionGeometry:
    """The section at state ``x`` with the transducer on ``mounting``.

    Parameters
    ----------
    x : the full state (xi, alpha [rad], delta [rad], ...), at least three entries; v is
        read from entry 14 when present (else 0).
    mounting : plunge, pitch, flap (the degree of freedom carrying the transducer) or none.
    section : the geometry (``a_h``, ``c``); the paper's section by default.
    offset : (X, Z) shift of the whole drawing, to set several sections side by side.
    """
    values = _floats(x)
    if len(values) < 3 or not all(map(math.isfinite, (xi := values[XI], alpha := values[ALPHA],
                                                       delta := values[DELTA]))):
        raise ValueError(f"the state needs finite xi, alpha and delta, got {values[:3]!r}")
    if mounting not in MOUNTINGS + ("none",):
        raise ValueError(f"mounting must be one of {', '.join(MOUNTINGS + ('none',))}, "
                         f"got {mounting!r}")
    section = section or Section()
    a, c = section.a_h, section.c
    v = values[V] if len(values) > V else 0.0
    ox, oz = (float(o) for o in offset)
    ea = (ox + a, oz - xi)
    main = Placement(ea, alpha)
    hinge = main.point(c - a, 0.0)
    flap = Placement(hinge, alpha + delta)
    rest_ea = (ox + a, oz)
    if mounting == "plunge":
        transducer = _zigzag((rest_ea[0], rest_ea[1] + PLUNGE_ANCHOR), ea)
    elif mounting == "pitch":       # ground to the main part, about the elastic axis
        transducer = _coil(np.array(ea), 0.0, alpha)
    elif mounting == "flap":        # main part to the flap, about the hinge
        transducer = _coil(np.array(hinge), alpha, alpha + delta)
    else:
        transducer = None
    return SectionGeometry(
        main=main, flap=flap, rest_origin=rest_ea, shape=outline(a, c),
        polyline=transducer, mounting=mounting, voltage=v, xi=xi, alpha=alpha, delta=delta)


def voltage_colour(v: float, scale: float) -> tuple[float, float, float]:
    """RGB in [0, 1] for the transducer at voltage ``v``: grey at 0, towards red for
    v > 0 and blue for v < 0, saturating at |v| = ``scale``."""
    if not (scale > 0 and math.isfinite(v)):
        return NEUTRAL
    t = max(-1.0, min(1.0, v / scale))
    (nr, ng, nb), (er, eg, eb), w = NEUTRAL, POSITIVE if t >= 0 else NEGATIVE, abs(t)
    return (nr + w * (er - nr), ng + w * (eg - ng), nb + w * (eb - nb))


def section_label(model: str, case: dict, v: float) -> str:
    """What a drawing of the section says: the model, U*, mounting, chi, r and v."""
    return label_head(model, case) + label_voltage(v)


def label_voltage(v: float) -> str:
    """The last line of :func:`section_label`."""
    return f"v = {v:+.4f}"


def label_head(model: str, case: dict) -> str:
    """The lines of :func:`section_label` before v's (the same while the case is)."""
    return (f"{model.upper()}  U* = {float(case['u_star']):.3f}\n"
            f"{case['mounting']}, chi = {float(case['chi']):g}, r = {float(case['r']):g}\n")
