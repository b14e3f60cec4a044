"""An independent reference for the ground friction of any footprint: the
least steady force that moves an object, from Coulomb friction integrated
over a dense sampling of its footprint (numpy, float64; nothing of the
solver under test).

For a planar body on uniform-coefficient Coulomb friction with pressure
``p(x)`` (total ``M g``), a twist ``xi = (vx, vy, w)`` moves the point x at
``v(x) = (vx - w y, vy + w x)`` and dissipates at most
``D(xi) = mu * integral p(x) |v(x)| dA`` (the support function of the limit
surface; Goyal, Ruina and Papadopoulos 1991). A force of magnitude F along
``d`` applied at ``q`` is the wrench ``F (d, q x d)``; the body stays still
while that wrench lies inside the limit surface, so the least moving force is

    F* = min over xi with (d, q x d) . xi > 0 of  D(xi) / ((d, q x d) . xi),

found here by a dense search over the sphere of twist directions and a local
refinement. Through the mass centre F* = mu M g for every shape (D(xi) >=
mu M g |v_centre|); at the end of a thin bar, across it, (sqrt 2 - 1) mu M g.
"""

from __future__ import annotations

import math

import numpy as np

from jaxtransport.world import shapes as shapes_

#: samples per footprint (C): the threshold converges to ~0.1 % at this count
SAMPLES = 40_000


def footprint_samples(shape: shapes_.Shape, n: int = SAMPLES):
    """``(x, y, w)``: a dense regular sampling of the footprint (shape frame,
    origin at the mass centre) and each sample's share of the load (sum 1;
    uniform, or the shape's linear load field, refitted on these samples)."""
    parts = shape.outline
    allp = np.concatenate(parts)
    lo, hi = allp.min(0), allp.max(0)
    pitch = math.sqrt(np.prod(hi - lo) / n)
    gx = np.arange(lo[0] + pitch / 2, hi[0], pitch)
    gy = np.arange(lo[1] + pitch / 2, hi[1], pitch)
    x, y = (a.reshape(-1) for a in np.meshgrid(gx, gy, indexing="ij"))
    if shape.is_disc:
        keep = x * x + y * y <= shape.radius ** 2
    else:
        keep = shapes_._inside_parts(tuple(np.asarray(p) for p in shape.parts), x, y)
    x, y = x[keep], y[keep]
    w = np.full(x.shape, 1.0 / x.size)
    if shape.loaded:  # the linear pressure field whose load centre is the mass centre (the origin)
        mx, my = x.mean(), y.mean()
        dx, dy = x - mx, y - my
        s = np.array([[(dx * dx).mean(), (dx * dy).mean()], [(dx * dy).mean(), (dy * dy).mean()]])
        a = np.linalg.solve(s, np.array([-mx, -my]))
        w = w * (1.0 + dx * a[0] + dy * a[1])
        w = w / w.sum()
    return x, y, w


def _ratio(twists: np.ndarray, wrench: np.ndarray, x, y, w) -> np.ndarray:
    """D(xi) / (wrench . xi) per unit mu M g for twists (K, 3); inf where the
    wrench does no work on the twist."""
    out = np.full(len(twists), np.inf)
    work = twists @ wrench
    idx = np.nonzero(work > 1e-12)[0]
    for k in range(0, len(idx), 64):  # 64 twists x the samples at a time
        i = idx[k:k + 64]
        vx, vy, om = (twists[i, j][:, None] for j in range(3))
        out[i] = (np.hypot(vx - om * y, vy + om * x) @ w) / work[i]
    return out


def _sphere(k: int) -> np.ndarray:
    """``k`` nearly even unit vectors (Fibonacci sphere)."""
    i = np.arange(k) + 0.5
    z = 1 - 2 * i / k
    phi = math.pi * (1 + 5 ** 0.5) * i
    r = np.sqrt(1 - z * z)
    return np.stack([r * np.cos(phi), r * np.sin(phi), z], 1)


def least_force(shape: shapes_.Shape, point, direction, samples: int = SAMPLES) -> float:
    """F* / (mu M g) for a force along ``direction`` at ``point`` (shape
    frame, m; the module docstring's formula)."""
    x, y, w = footprint_samples(shape, samples)
    d = np.asarray(direction, np.float64)
    d = d / np.linalg.norm(d)
    q = np.asarray(point, np.float64)
    scale = max(shape.bounding_radius, 1e-6)
    # twists as (vx, vy, w * scale): angular and linear parts on one footing
    wrench = np.array([d[0], d[1], (q[0] * d[1] - q[1] * d[0]) / scale])
    xs, ys = x / scale, y / scale
    dirs = _sphere(4000)
    r = _ratio(dirs, wrench, xs, ys, w)
    best = dirs[np.argmin(r)]
    step = 0.05
    fbest = float(r.min())
    rng = np.random.default_rng(0)
    for _ in range(400):  # local refinement: random directions around the best, shrinking
        if step <= 1e-5:
            break
        cand = best + step * rng.standard_normal((24, 3))
        cand = cand / np.linalg.norm(cand, axis=1, keepdims=True)
        rc = _ratio(cand, wrench, xs, ys, w)
        k = int(np.argmin(rc))
        if rc[k] < fbest * (1 - 1e-7):  # a real gain; a crawl by rounding shrinks the step
            best, fbest = cand[k], float(rc[k])
        else:
            step *= 0.5
    return fbest
