"""Object shapes beyond the cuboid: a disc, a convex polygon, and compound
shapes made of convex parts (L, T, U, a cross, a bar with a stub).

A :class:`Shape` is static configuration (``SimConfig.shape``; hashable): its
geometry fixes array shapes (parts, edges, footprint points). ``None`` is the
paper's cuboid, whose length and width stay traced ``SimParams`` fields and
whose code path is unchanged. Every shape is stored in its own frame with the
origin at its mass centre, so the world step treats it exactly as the cuboid
(position = mass centre, angle = the frame's rotation).

Mass properties come from the footprint: uniform density by default (the
centroid and polar moment of the union of the parts, exact polygon formulas;
a disc R: I = M R^2 / 2); or, for an asymmetric load, an explicit mass centre
(``mass_centre``): the inertia is then the uniform footprint's moved to that
centre (parallel axes), and the ground pressure is the linear field over the
footprint whose load centre is the mass centre (docs/MODEL.md section 10).

Ground friction for any shape is distributed over footprint points
(:attr:`Shape.points`): the cells of a square grid clipped to the footprint,
each at its cell's centroid with its share of the load (sub-sampled). The
ellipse model takes its caps from the same footprint: ``mu M g`` and
``ground_torque * 2 * mean |r| * mu M g`` (for a thin bar, 2 mean |r| = L/2:
the cuboid's formula).

Specs (the command line's ``--object``): ``box:L,W``, ``disc:R``,
``polygon:x1,y1;x2,y2;...`` (m, counter-clockwise, convex), ``l-shape:A,B,T``,
``t-shape:A,B,T``, ``u-shape:A,B,T``, ``cross:A,T``, ``stub-bar:L,W,S,T``, a
JSON file ``{"parts": [[[x, y], ...], ...], "mass_centre": [x, y]}``, or
``hull:SPEC``: the convex hull of SPEC's footprint, of uniform density (a
concave shape with its corners filled).
"""

from __future__ import annotations

import dataclasses
import functools
import json
import math
import os

import numpy as np

from jaxtransport.config import ConfigError

#: footprint points of the ground friction for a shape (C): about this many
#: grid cells fall inside the footprint
FOOTPRINT_POINTS = 32
#: sub-samples per cell side when a cell's share of the footprint is measured (C)
SUBSAMPLE = 8
#: polygon vertices of a disc where one is needed off the hot path (drawing,
#: the arena check) (C)
DISC_VERTICES = 48

KINDS = ("box", "disc", "polygon", "l-shape", "t-shape", "u-shape", "cross", "stub-bar", "hull", "json")


def _area_centroid_inertia(poly: np.ndarray):
    """Area, centroid and polar second moment about the origin (per unit
    density) of a counter-clockwise polygon (V, 2): the shoelace formulas."""
    x, y = poly[:, 0], poly[:, 1]
    xn, yn = np.roll(x, -1), np.roll(y, -1)
    c = x * yn - xn * y
    a = c.sum() / 2
    cx = ((x + xn) * c).sum() / (6 * a)
    cy = ((y + yn) * c).sum() / (6 * a)
    jz = ((x * x + x * xn + xn * xn + y * y + y * yn + yn * yn) * c).sum() / 12
    return a, np.array([cx, cy]), jz


def _check_convex(poly: np.ndarray, label: str) -> None:
    if poly.ndim != 2 or poly.shape[1] != 2 or poly.shape[0] < 3:
        got = poly.shape[0] if poly.ndim == 2 else 0
        raise ConfigError(f"{label}: a polygon needs at least 3 vertices (x, y), got {got}")
    if not np.all(np.isfinite(poly)):
        raise ConfigError(f"{label}: vertices must be finite numbers")
    e = np.roll(poly, -1, 0) - poly
    lengths = np.hypot(e[:, 0], e[:, 1])
    scale = float(np.max(np.abs(poly))) or 1.0
    if np.any(lengths <= 1e-6 * scale):
        raise ConfigError(f"{label}: repeated vertices (an edge of zero length)")
    turn = e[:, 0] * np.roll(e[:, 1], -1) - e[:, 1] * np.roll(e[:, 0], -1)
    area = _area_centroid_inertia(poly)[0]
    if abs(area) <= 1e-9:
        raise ConfigError(f"{label}: degenerate polygon (zero area)")
    if area < 0:
        raise ConfigError(f"{label}: vertices are clockwise; give them counter-clockwise")
    tol = 1e-9 * scale * scale
    if np.any(turn < -tol):
        at = (int(np.argmin(turn)) + 1) % len(poly) + 1
        raise ConfigError(f"{label}: not convex (a concave corner at vertex {at}); "
                          "give a concave shape as convex parts (a JSON file of parts)")
    if np.any(np.abs(turn) <= tol):
        at = (int(np.argmin(np.abs(turn))) + 1) % len(poly) + 1
        raise ConfigError(f"{label}: three vertices in a line (vertex {at} is on an edge)")


def _overlap(a: np.ndarray, b: np.ndarray, tol: float) -> bool:
    """Whether two convex polygons overlap with positive area (separating axes)."""
    for poly in (a, b):
        e = np.roll(poly, -1, 0) - poly
        normals = np.stack([e[:, 1], -e[:, 0]], 1) / np.hypot(e[:, 0], e[:, 1])[:, None]
        for n in normals:
            pa, pb = a @ n, b @ n
            if pa.max() <= pb.min() + tol or pb.max() <= pa.min() + tol:
                return False
    return True


def _inside_parts(parts, x, y) -> np.ndarray:
    """Whether points (x, y) lie inside any of the convex parts (numpy)."""
    inside = np.zeros(np.shape(x), bool)
    for poly in parts:
        ok = np.ones(np.shape(x), bool)
        for (ax, ay), (bx, by) in zip(poly, np.roll(poly, -1, 0)):
            ok &= (bx - ax) * (y - ay) - (by - ay) * (x - ax) >= 0
        inside |= ok
    return inside


@dataclasses.dataclass(frozen=True)
class Shape:
    """An object footprint, static and hashable (see the module docstring).

    ``parts``: convex polygons (counter-clockwise vertex tuples, m) in the
    shape's frame, origin at the mass centre; empty for a disc. ``radius``:
    the disc's radius (m; 0 for polygons). ``spec``: the text it was made
    from (recorded in results; :func:`parse` rebuilds it)."""

    spec: str
    parts: tuple = ()
    radius: float = 0.0
    #: uniform density (False) or an explicit mass centre (True): the ground
    #: load is then the linear pressure field centred on the mass centre
    loaded: bool = False
    #: the footprint's centroid in this frame (m): (0, 0) unless ``loaded``
    centroid: tuple = (0.0, 0.0)

    @property
    def is_disc(self) -> bool:
        return self.radius > 0

    @property
    def name(self) -> str:
        """The kind, as a label names it (``disc``, ``l-shape``, ``polygon``)."""
        return self.spec.split(":", 1)[0] if ":" in self.spec else "json"

    @functools.cached_property
    def area(self) -> float:
        if self.is_disc:
            return math.pi * self.radius ** 2
        return float(sum(_area_centroid_inertia(np.asarray(p))[0] for p in self.parts))

    @functools.cached_property
    def gyration2(self) -> float:
        """I / M (m^2) about the mass centre."""
        if self.is_disc:
            return self.radius ** 2 / 2
        jz = sum(_area_centroid_inertia(np.asarray(p))[2] for p in self.parts)
        return float(jz / self.area)

    @functools.cached_property
    def outline(self) -> tuple:
        """Drawing outlines: one (V, 2) array per part (a disc as a polygon)."""
        if self.is_disc:
            a = np.linspace(0, 2 * np.pi, DISC_VERTICES, endpoint=False)
            return (np.stack([self.radius * np.cos(a), self.radius * np.sin(a)], 1),)
        return tuple(np.asarray(p, np.float64) for p in self.parts)

    @functools.cached_property
    def vertices(self) -> np.ndarray:
        """Every distinct vertex of the parts (K, 2): the points that can
        touch a wall."""
        v = np.concatenate([np.asarray(p) for p in self.parts])
        return np.unique(np.round(v, 9), axis=0)

    @functools.cached_property
    def bounding_radius(self) -> float:
        """The farthest point of the footprint from the mass centre (m)."""
        if self.is_disc:
            return self.radius
        return float(np.max(np.hypot(self.vertices[:, 0], self.vertices[:, 1])))

    @functools.cached_property
    def principal_angle(self) -> float:
        """The direction of the footprint's long principal axis (rad, in
        [0, pi)): the Fig. 2a "long sides" are the faces across it."""
        x, y, w = self.points
        sxx, syy, sxy = (w * x * x).sum(), (w * y * y).sum(), (w * x * y).sum()
        scale = sxx + syy
        if abs(sxy) < 1e-9 * scale:  # symmetric about x or y (sampling rounding aside)
            return 0.0 if sxx >= syy - 1e-9 * scale else math.pi / 2
        angle = float(np.mod(0.5 * np.arctan2(2 * sxy, sxx - syy), np.pi))
        return 0.0 if angle > math.pi - 1e-9 else angle

    @functools.cached_property
    def extents(self) -> tuple:
        """Half extents of the footprint along and across its principal axis,
        measured from the mass centre: (+along, -along, +across, -across), m."""
        c, s = math.cos(self.principal_angle), math.sin(self.principal_angle)
        pts = np.concatenate(self.outline)
        u, v = pts @ np.array([c, s]), pts @ np.array([-s, c])
        return float(u.max()), float(-u.min()), float(v.max()), float(-v.min())

    @functools.cached_property
    def points(self):
        """Footprint points of the ground friction: ``(x, y, w)`` (K,) each,
        the cells of a square grid clipped to the footprint at their
        centroids, ``w`` their shares of the load (sum 1)."""
        parts = self.outline if self.is_disc else tuple(np.asarray(p) for p in self.parts)
        allp = np.concatenate(parts)
        lo, hi = allp.min(0), allp.max(0)
        pitch = math.sqrt(self.area / FOOTPRINT_POINTS)
        nx, ny = max(1, int(np.ceil((hi[0] - lo[0]) / pitch))), max(1, int(np.ceil((hi[1] - lo[1]) / pitch)))
        px, py = (hi[0] - lo[0]) / nx, (hi[1] - lo[1]) / ny
        sub = (np.arange(SUBSAMPLE) + 0.5) / SUBSAMPLE
        xs, ys, ws = [], [], []
        for i in range(nx):
            for j in range(ny):
                gx = lo[0] + (i + sub[:, None]) * px + 0 * sub[None]
                gy = lo[1] + (j + sub[None]) * py + 0 * sub[:, None]
                if self.is_disc:
                    ins = gx * gx + gy * gy <= self.radius ** 2
                else:
                    ins = _inside_parts(parts, gx, gy)
                k = ins.sum()
                if k:
                    xs.append(gx[ins].mean())
                    ys.append(gy[ins].mean())
                    ws.append(float(k))
        x, y, w = np.asarray(xs), np.asarray(ys), np.asarray(ws)
        w = w / w.sum()
        # a linear pressure field over the points with its load centre at the
        # mass centre (the origin): for uniform density it removes the cells'
        # sampling error (a sliding object feels no spurious torque); with an
        # explicit mass centre it is that load's pressure
        mx, my = (w * x).sum(), (w * y).sum()
        dx, dy = x - mx, y - my
        s = np.array([[(w * dx * dx).sum(), (w * dx * dy).sum()], [(w * dx * dy).sum(), (w * dy * dy).sum()]])
        a = np.linalg.lstsq(s, np.array([-mx, -my]), rcond=None)[0]
        w = w * (1.0 + dx * a[0] + dy * a[1])
        if np.any(w < 0):
            raise ConfigError(f"{self.spec}: the mass centre lies too far from the footprint's centroid "
                              "(part of the footprint would lift off the ground)")
        w = w / w.sum()
        return x, y, w

    @functools.cached_property
    def mean_radius(self) -> float:
        """The load-weighted mean distance of the footprint from the mass
        centre (m): the torque cap of pure rotation / (mu M g)."""
        x, y, w = self.points
        return float((w * np.hypot(x, y)).sum())

    def describe(self) -> str:
        if self.is_disc:
            return f"disc, radius {100 * self.radius:.1f} cm"
        n = len(self.parts)
        return (f"{self.name}, {n} convex part{'s' if n > 1 else ''}, {10000 * self.area:.0f} cm^2, "
                f"reaching {100 * self.bounding_radius:.1f} cm from its mass centre")


def _numbers(text: str, label: str) -> list[float]:
    try:
        out = [float(v) for v in text.split(",")]
    except ValueError:
        raise ConfigError(f"{label}: expected numbers separated by commas, got {text!r}") from None
    if not all(math.isfinite(v) for v in out):
        raise ConfigError(f"{label}: numbers must be finite, got {text!r}")
    return out


def _args(kind: str, text: str, count: int, label: str) -> list[float]:
    v = _numbers(text, label)
    if len(v) != count:
        raise ConfigError(f"{label}: {kind} takes {count} numbers, got {len(v)}")
    if any(x <= 0 for x in v):
        raise ConfigError(f"{label}: every size must be positive (m)")
    return v


def _rect(x0, y0, x1, y1):
    return [(x0, y0), (x1, y0), (x1, y1), (x0, y1)]


def _compound_parts(kind: str, text: str, label: str) -> list:
    """The convex parts of the named compound shapes (m, before centring)."""
    if kind == "l-shape":  # legs A (along x) and B (along y), thickness T, the corner at the origin
        a, b, t = _args(kind, text, 3, label)
        if t >= min(a, b):
            raise ConfigError(f"{label}: the thickness T must be less than both legs A and B")
        return [_rect(0, 0, a, t), _rect(0, t, t, b)]
    if kind == "t-shape":  # a bar A long on top, a stem B long below, thickness T
        a, b, t = _args(kind, text, 3, label)
        if t >= a:
            raise ConfigError(f"{label}: the thickness T must be less than the bar A")
        return [_rect(-a / 2, 0, a / 2, t), _rect(-t / 2, -b, t / 2, 0)]
    if kind == "u-shape":  # a base A wide, two arms B tall, thickness T
        a, b, t = _args(kind, text, 3, label)
        if 2 * t >= a or t >= b:
            raise ConfigError(f"{label}: the thickness T must be less than A / 2 and B")
        return [_rect(0, 0, a, t), _rect(0, t, t, b), _rect(a - t, t, a, b)]
    if kind == "cross":  # arms A from tip to tip, thickness T
        a, t = _args(kind, text, 2, label)
        if t >= a:
            raise ConfigError(f"{label}: the thickness T must be less than the span A")
        return [_rect(-a / 2, -t / 2, a / 2, t / 2), _rect(-t / 2, t / 2, t / 2, a / 2),
                _rect(-t / 2, -a / 2, t / 2, -t / 2)]
    if kind == "stub-bar":  # a bar L x W, a stub S long and T wide on one long face, at its end
        L, W, S, T = _args(kind, text, 4, label)
        if T >= L:
            raise ConfigError(f"{label}: the stub's width T must be less than the bar's length L")
        return [_rect(-L / 2, -W / 2, L / 2, W / 2), _rect(L / 2 - T, W / 2, L / 2, W / 2 + S)]
    raise AssertionError(kind)


def make_shape(parts, spec: str, mass_centre=None) -> Shape:
    """A :class:`Shape` from convex parts (each (V, 2), counter-clockwise, m),
    checked (convex, counter-clockwise, not degenerate, parts not
    overlapping) and moved so that its mass centre (the footprint's centroid,
    or ``mass_centre`` in the parts' frame) is the origin."""
    polys = [np.asarray(p, np.float64) for p in parts]
    if not polys:
        raise ConfigError(f"{spec}: a shape needs at least one part")
    for i, p in enumerate(polys):
        _check_convex(p, spec if len(polys) == 1 else f"{spec}: part {i + 1}")
    scale = max(float(np.max(np.abs(p))) for p in polys)
    for i in range(len(polys)):
        for j in range(i + 1, len(polys)):
            if _overlap(polys[i], polys[j], 1e-9 * scale):
                raise ConfigError(f"{spec}: parts {i + 1} and {j + 1} overlap (give parts that only share edges)")
    stats = [_area_centroid_inertia(p) for p in polys]
    area = sum(s[0] for s in stats)
    centroid = sum(s[0] * s[1] for s in stats) / area
    loaded = mass_centre is not None
    centre = centroid if not loaded else np.asarray(mass_centre, np.float64).reshape(2)
    if loaded:
        if not np.all(np.isfinite(centre)):
            raise ConfigError(f"{spec}: mass_centre must be two finite numbers")
        if not _inside_parts(polys, np.array([centre[0]]), np.array([centre[1]]))[0]:
            raise ConfigError(f"{spec}: the mass centre {centre.tolist()} lies outside the footprint")
    moved = tuple(tuple((float(x), float(y)) for x, y in np.round(p - centre, 12)) for p in polys)
    shape = Shape(spec=spec, parts=moved, loaded=loaded,
                  centroid=tuple(float(v) for v in (centroid - centre)) if loaded else (0.0, 0.0))
    _ = shape.points  # the load field is checked here (ConfigError), not on first use
    return shape


def parse(spec: str | None, box_as_polygon: bool = False) -> Shape | None:
    """A shape from its spec (the module docstring); ``None`` for the cuboid
    (``None`` or ``box:...``, whose sizes :func:`box_size` reads; with
    ``box_as_polygon`` a box is that rectangle as a polygon shape). Bad
    specs raise ConfigError with one line naming the problem."""
    if spec is None:
        return None
    spec = spec.strip()
    if spec.lower().startswith("hull:"):
        text = spec[5:].strip()
        if not text:
            raise ConfigError(f"--object {spec}: expected hull:SPEC with SPEC an object spec")
        inner = from_spec(text) if text.startswith("json:") else parse(text, box_as_polygon=True)
        return inner if inner.is_disc else make_shape([convex_hull(inner)], spec=f"hull:{inner.spec}")
    if spec.endswith(".json") or os.path.isfile(spec):
        return _from_json(spec)
    kind, sep, text = spec.partition(":")
    kind = kind.strip().lower()
    label = f"--object {spec}"
    if not sep or kind not in KINDS or kind == "json":
        kinds = ", ".join(k for k in KINDS if k != "json")
        raise ConfigError(f"--object: expected KIND:NUMBERS with KIND one of {kinds}, or a JSON file of parts; "
                          f"got {spec!r}")
    if kind == "box":
        length, width = box_size(spec)
        if box_as_polygon:
            return make_shape([_rect(-length / 2, -width / 2, length / 2, width / 2)], spec=f"box:{text}")
        return None
    if kind == "disc":
        (r,) = _args(kind, text, 1, label)
        return Shape(spec=f"disc:{r:g}", radius=float(r))
    if kind == "polygon":
        verts = [_numbers(v, label) for v in text.split(";") if v.strip()]
        if any(len(v) != 2 for v in verts):
            raise ConfigError(f"{label}: each vertex is x,y (m), vertices separated by ';'")
        return make_shape([verts], spec=f"polygon:{text}")
    return make_shape(_compound_parts(kind, text, label), spec=f"{kind}:{text}")


def box_size(spec: str) -> tuple[float, float]:
    """(length, width) of a ``box:L,W`` spec (m)."""
    kind, _, text = spec.partition(":")
    l_, w_ = _args("box", text, 2, f"--object {spec}")
    if w_ > l_:
        raise ConfigError(f"--object {spec}: the length L is the longer side (give box:{w_:g},{l_:g})")
    return l_, w_


def _from_json(path: str) -> Shape:
    try:
        with open(path) as f:
            d = json.load(f)
    except FileNotFoundError:
        raise ConfigError(f"--object {path}: no such file") from None
    except (OSError, json.JSONDecodeError) as e:
        raise ConfigError(f"--object {path}: not a JSON file of parts ({e})") from None
    if not isinstance(d, dict) or not isinstance(d.get("parts"), list):
        raise ConfigError(f"--object {path}: expected {{\"parts\": [[[x, y], ...], ...]}}")
    try:
        parts = [np.asarray(p, np.float64) for p in d["parts"]]
    except (TypeError, ValueError):
        raise ConfigError(f"--object {path}: each part is a list of [x, y] vertices") from None
    unknown = sorted(set(d) - {"parts", "mass_centre", "name"})
    if unknown:
        raise ConfigError(f"--object {path}: unknown key(s) {', '.join(unknown)}")
    spec = "json:" + json.dumps({k: d[k] for k in ("parts", "mass_centre") if k in d}, separators=(",", ":"))
    return make_shape(parts, spec=spec, mass_centre=d.get("mass_centre"))


def from_spec(spec: str | None) -> Shape | None:
    """The shape of a recorded :attr:`Shape.spec` (as results store it): a
    ``json:{...}`` spec names its parts, a ``box:`` spec is that rectangle
    as a polygon (a recorded spec is always a Shape's)."""
    if spec is not None and spec.startswith("json:"):
        d = json.loads(spec[5:])
        return make_shape(d["parts"], spec=spec, mass_centre=d.get("mass_centre"))
    return parse(spec, box_as_polygon=True)


# --- geometry on arrays (jax.numpy or numpy), batch-minor ------------------


def _edges(poly):
    """(ax, ay, bx, by, nx, ny, d) per edge: endpoints, outward unit normal,
    offset n . a (Python floats)."""
    out = []
    for (ax, ay), (bx, by) in zip(poly, poly[1:] + poly[:1]):
        ex, ey = bx - ax, by - ay
        ln = math.hypot(ex, ey)
        nx, ny = ey / ln, -ex / ln
        out.append((ax, ay, bx, by, nx, ny, nx * ax + ny * ay))
    return out


def part_disc_contact(poly, lx, ly, radius, xp):
    """A disc at (lx, ly) (shape frame) against one convex part: ``(nx, ny,
    pen)``, the unit normal from the part to the disc and the penetration
    (m, negative = gap). A centre inside leaves through the nearest edge."""
    best = None
    sep = None
    for ax, ay, bx, by, nx, ny, d in _edges(poly):
        s = nx * lx + ny * ly - d
        if sep is None:
            sep, snx, sny = s, xp.full_like(s, nx), xp.full_like(s, ny)
        else:
            take = s > sep
            sep = xp.where(take, s, sep)
            snx, sny = xp.where(take, nx, snx), xp.where(take, ny, sny)
        ex, ey = bx - ax, by - ay
        t = xp.clip(((lx - ax) * ex + (ly - ay) * ey) / (ex * ex + ey * ey), 0.0, 1.0)
        qx, qy = lx - (ax + t * ex), ly - (ay + t * ey)
        d2 = qx * qx + qy * qy
        if best is None:
            best, bqx, bqy = d2, qx, qy
        else:
            take = d2 < best
            best = xp.where(take, d2, best)
            bqx, bqy = xp.where(take, qx, bqx), xp.where(take, qy, bqy)
    dist = xp.sqrt(best)
    outside = sep > 0
    inv = 1.0 / xp.maximum(dist, 1e-9)
    nx = xp.where(outside, bqx * inv, snx)
    ny = xp.where(outside, bqy * inv, sny)
    pen = xp.where(outside, radius - dist, radius - sep)
    return nx, ny, pen


def disc_contact(shape: Shape, lx, ly, radius, xp):
    """Every part against a disc (robot) at (lx, ly) in the shape frame:
    ``(nx, ny, pen)``, each (P, ...) (a disc object: P = 1)."""
    if shape.is_disc:
        dist = xp.sqrt(lx * lx + ly * ly)
        inv = 1.0 / xp.maximum(dist, 1e-9)
        far = dist > 1e-9
        nx, ny = xp.where(far, lx * inv, 1.0), xp.where(far, ly * inv, 0.0)
        return nx[None], ny[None], (shape.radius + radius - dist)[None]
    res = [part_disc_contact(list(p), lx, ly, radius, xp) for p in shape.parts]
    return tuple(xp.stack([r[k] for r in res]) for k in range(3))


def nearest_part(nx, ny, pen, xp):
    """The deepest of the parts' contacts: (P, ...) each -> (...)."""
    if pen.shape[0] == 1:
        return nx[0], ny[0], pen[0]
    k = xp.argmax(pen, 0)
    take = lambda a: xp.take_along_axis(a, k[None], 0)[0]  # noqa: E731
    return take(nx), take(ny), xp.max(pen, 0)


def ray_distance(shape: Shape, ox, oy, dx, dy, xp):
    """Distance along rays (shape frame; unit directions) to the footprint: 0
    from inside, inf if missed (each part's Cyrus-Beck clip, the least)."""
    if shape.is_disc:
        b = ox * dx + oy * dy
        c = ox * ox + oy * oy - shape.radius ** 2
        disc = b * b - c
        t = -b - xp.sqrt(xp.maximum(disc, 0.0))
        return xp.where(c <= 0, 0.0, xp.where((disc >= 0) & (t >= 0), t, xp.inf))
    best = None
    for poly in shape.parts:
        t_in, t_out = xp.zeros_like(ox) - xp.inf, xp.zeros_like(ox) + xp.inf
        for _, _, _, _, nx, ny, d in _edges(list(poly)):
            num = d - (nx * ox + ny * oy)  # >= 0: origin inside this edge's half plane
            den = nx * dx + ny * dy
            par = xp.abs(den) <= 1e-9
            t = num / xp.where(par, 1.0, den)
            t_in = xp.where(~par & (den < 0), xp.maximum(t_in, t), t_in)
            t_out = xp.where(~par & (den > 0), xp.minimum(t_out, t), t_out)
            t_out = xp.where(par & (num < 0), -xp.inf, t_out)
        hit = (t_out >= xp.maximum(t_in, 0.0)) & (t_out >= 0)
        t = xp.where(hit, xp.maximum(t_in, 0.0), xp.inf)
        best = t if best is None else xp.minimum(best, t)
    return best


def inside(shape: Shape, lx, ly, xp):
    """Whether points (shape frame) lie inside the footprint."""
    if shape.is_disc:
        return lx * lx + ly * ly < shape.radius ** 2
    out = None
    for poly in shape.parts:
        ok = None
        for _, _, _, _, nx, ny, d in _edges(list(poly)):
            s = nx * lx + ny * ly < d
            ok = s if ok is None else ok & s
        out = ok if out is None else out | ok
    return out


def in_pocket(shape: Shape, lx, ly) -> np.ndarray:
    """Whether points (shape frame, NumPy) lie in a concave pocket of the
    footprint: inside its convex hull but outside the footprint itself (never,
    for a disc or a convex polygon). A robot centre there sits in a concave
    corner, against two faces at once."""
    lx, ly = np.asarray(lx, np.float64), np.asarray(ly, np.float64)
    if shape.is_disc or len(shape.parts) == 1:
        return np.zeros(np.broadcast(lx, ly).shape, bool)
    hull = Shape(spec="hull", parts=(convex_hull(shape),))
    return inside(hull, lx, ly, np) & ~inside(shape, lx, ly, np)


def convex_hull(shape: Shape) -> tuple:
    """The convex hull of a polygon shape's parts: counter-clockwise vertex
    tuples in the shape's frame (Andrew's monotone chain)."""
    if shape.is_disc:
        raise ConfigError(f"{shape.spec}: a disc has no vertices")
    pts = sorted({v for p in shape.parts for v in p})
    cross = lambda o, a, b: (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0])  # noqa: E731
    lower, upper = [], []
    for chain, seq in ((lower, pts), (upper, pts[::-1])):
        for q in seq:
            while len(chain) >= 2 and cross(chain[-2], chain[-1], q) <= 1e-15:
                chain.pop()
            chain.append(q)
    return tuple(lower[:-1] + upper[:-1])


def size(shape: Shape) -> tuple[float, float]:
    """(length, width) of a shape's footprint along and across its principal
    axis (m): what ``SimParams.obj_length`` and ``obj_width`` hold for it
    (the physics reads the shape itself; these name its size in labels)."""
    e = shape.extents
    return e[0] + e[1], e[2] + e[3]
