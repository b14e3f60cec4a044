"""The calibration checks of MODEL.md section 6, with scripted pushers.

Each check returns a :class:`Check` (name, measured, required, pass). The
same functions back ``jaxtransport calibrate`` and the test suite.

Every check takes ``world`` (SimParams field -> number, as ``--world`` gives
it): the checks then run in that changed world, so a sensitivity study can see
which of the paper's facts still hold in it (a changed ``mu_object`` or
``push_force`` moves the thresholds; ``mu_contact`` leaves straight pushes
alone). ``None``: the calibrated model.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import jax
import jax.numpy as jnp
import numpy as np

from jaxtransport.config import MASS_PER_ROBOT, ConfigError, SimConfig, check_world, default_params, noiseless
from jaxtransport import policies, scenarios
from jaxtransport.world import shapes as shapes_
from jaxtransport.rollout import run_batch
from jaxtransport.struct import stack_trees

STEPS_60S = 462  # 60 s of 0.13 s control steps
PIVOT = math.sqrt(2.0) - 1.0  # least end-push force of a thin bar / (mu m g)


class Check(NamedTuple):
    name: str
    measured: float
    required: str
    passed: bool

    def as_dict(self) -> dict:
        return {"name": self.name, "measured": float(self.measured), "required": self.required, "pass": bool(self.passed)}


def _push_many(jobs, base: SimConfig, steps: int = STEPS_60S):
    """Scripted pushers (both wheels at full speed) for many scenes at once.

    ``jobs``: list of ``(params, bodies)`` (unbatched). Scenes with the same
    number of robots run as one batch with per-trial parameters, so the whole
    calibration compiles once per group size. Returns a list of
    ``(displacement m, |rotation| deg)``."""
    out = [None] * len(jobs)
    by_n = {}
    for i, (_, b) in enumerate(jobs):
        by_n.setdefault(int(b.robot_pos.shape[0]), []).append(i)
    for n, idx in by_n.items():
        cfg = base.replace(n_robots=n, walls=False)
        params = stack_trees([jobs[i][0] for i in idx])
        bodies = stack_trees([jobs[i][1] for i in idx])
        keys = jax.random.split(jax.random.key(0), len(idx))
        final, _ = run_batch(keys, bodies, jnp.ones(2), params, cfg, policies.CONSTANT, steps, params_batched=True)
        disp = np.linalg.norm(np.asarray(final.bodies.obj_pos - final.obj_start), axis=-1)
        rot = np.degrees(np.abs(np.asarray(final.bodies.obj_theta - bodies.obj_theta)))
        for k, i in enumerate(idx):
            out[i] = (float(disp[k]), float(rot[k]))
    return out


def _params(world: dict | None, **protocol):
    """:func:`default_params` with a check's own fields (``protocol``) and the
    changed ``world`` (``None``: the calibrated model)."""
    return default_params(**protocol, **(world or {}))


def _scripted(length: float, mass: float, world: dict | None = None):
    """The noiseless world of a scripted push (no trial ends by distance)."""
    return noiseless(_params(world, obj_length=length, obj_mass=mass, success_distance=100.0))


def _pitch(params) -> float:
    """Centre spacing of robots side by side: one diameter and 2 mm."""
    return 2 * float(params.robot_radius) + 0.002


def _offsets(k: int, pitch: float) -> np.ndarray:
    """``k`` positions ``pitch`` apart, centred on 0."""
    return (np.arange(k) - (k - 1) / 2) * pitch


def _single(length: float, mass: float, offset: float, world: dict | None = None):
    params = _scripted(length, mass, world)
    return params, scenarios.face_start(params, SimConfig(n_robots=1), [offset])


def _row(n_push: int, mass: float, length: float, world: dict | None = None):
    params = _scripted(length, mass, world)
    return params, scenarios.face_start(params, SimConfig(n_robots=n_push), _offsets(n_push, _pitch(params)))


def check_pushers(base: SimConfig, groups=(3, 4, 5, 6), world: dict | None = None) -> list[Check]:
    """Checks 1-3 (L, H, R with one scripted pusher) and 4 (forces add: N
    robots side by side move 0.95 N F_r/(mu g) and not 1.05 N F_r/(mu g); for
    N = 3..6 also N - 1 robots leave N*150 g still and N robots move N*163.3 g).
    Each entry: (job, check built from (displacement, rotation))."""
    entries = [
        (_single(0.30, 0.150, 0.0, world), lambda d, r: Check("L: 30 cm / 150 g, centre push, displacement (m)", d, ">= 0.3", d >= 0.3)),
    ]
    h_jobs = [_single(0.30, 0.600, o, world) for o in (0.0, 0.075, 0.15)]
    entries += [
        (_single(0.40, 0.400, 0.20, world), lambda d, r: Check("R: 40 cm / 400 g, end push, rotation (deg)", r, ">= 20", r >= 20.0)),
        (_single(0.40, 0.400, 0.0, world), lambda d, r: Check("R: 40 cm / 400 g, centre push, displacement (m)", d, "< 0.01", d < 0.01)),
    ]
    p = _params(world)
    unit = float(p.push_force / (p.mu_object * p.gravity))  # kg one robot can just move
    pitch = _pitch(p)

    def moves(name):
        return lambda d, r: Check(name, d, ">= 0.5", d >= 0.5)

    def still(name):
        return lambda d, r: Check(name, d, "< 0.01", d < 0.01)

    for n in groups:
        length = n * pitch + 0.06
        light, heavy = 0.95 * n * unit, 1.05 * n * unit
        entries.append((_row(n, light, length, world), moves(f"forces add: {n} robots move {light:.3f} kg (m)")))
        entries.append((_row(n, heavy, length, world), still(f"forces add: {n} robots leave {heavy:.3f} kg still (m)")))
        if 3 <= n <= 6:
            m_still, m_move = n * MASS_PER_ROBOT[0], n * MASS_PER_ROBOT[1]
            entries.append((_row(n - 1, m_still, length, world), still(f"{n - 1} robots leave {m_still:.3f} kg still (m)")))
            entries.append((_row(n, m_move, length, world), moves(f"{n} robots move {m_move:.3f} kg (m)")))
    res = _push_many(h_jobs + [job for job, _ in entries], base)
    hd, hr = max(x[0] for x in res[:3]), max(x[1] for x in res[:3])
    checks = [make(*r) for (_, make), r in zip(entries, res[3:])]
    return (
        checks[:1]
        + [
            Check("H: 30 cm / 600 g, centre/quarter/end push, max displacement (m)", hd, "< 0.01", hd < 0.01),
            Check("H: 30 cm / 600 g, centre/quarter/end push, max rotation (deg)", hr, "< 2", hr < 2.0),
        ]
        + checks[1:]
    )


def least_moving_force(base: SimConfig, length: float, mass: float, at_end: bool, factors: np.ndarray, steps: int = 40,
                       world: dict | None = None):
    """The least steady force (as a multiple of mu_o m g) in ``factors`` that
    moves a bar: applied perpendicular to its long axis at its centre or at one
    end, for ``steps`` control steps; moved = > 1 mm or > 0.1 deg. NaN if none."""
    cfg = base.replace(n_robots=1, walls=False)
    p0 = _scripted(length, mass, world)
    mg = float(p0.mu_object * p0.obj_mass * p0.gravity)
    point = jnp.array([length / 2 if at_end else 0.0, 0.0])

    f = jnp.asarray(factors, jnp.float32)
    k = f.shape[0]
    params = jax.tree_util.tree_map(lambda x: jnp.broadcast_to(x, (k,) + x.shape), p0)
    params = params.replace(
        ext_force=jnp.stack([jnp.zeros(k), f * mg], -1), ext_point=jnp.broadcast_to(point, (k, 2))
    )
    far = scenarios.make_bodies([[50.0, 50.0]], [0.0], jnp.zeros(2), 0.0, cfg)  # robot out of the way
    bodies = stack_trees([far] * k)
    keys = jax.random.split(jax.random.key(0), k)
    final, _ = run_batch(keys, bodies, jnp.zeros(2), params, cfg, policies.CONSTANT, steps, params_batched=True)
    d = jnp.linalg.norm(final.bodies.obj_pos, axis=-1)
    th = jnp.abs(final.bodies.obj_theta)
    moved = (np.asarray(d) > 1e-3) | (np.degrees(np.asarray(th)) > 0.1)
    return float(factors[np.argmax(moved)]) if moved.any() else float("nan")


def _two_rows(front: int, back: int, mass: float, length: float, world: dict | None = None):
    """``front`` robots touching the lower long face side by side, ``back``
    robots right behind them (touching the front row), all facing the object."""
    n = front + back
    cfg = SimConfig(n_robots=n)
    params = _scripted(length, mass, world)
    pitch = _pitch(params)
    # the front row as _row places it (face_start: 1 mm off the face)
    y0 = -(float(params.obj_width) / 2 + float(params.robot_radius) + 0.001)
    pos = [(x, y0) for x in _offsets(front, pitch)] + [(x, y0 - pitch) for x in _offsets(back, pitch)]
    return params, scenarios.explicit_start(np.asarray(pos), np.full(n, np.pi / 2), params, cfg)


def check_chains(base: SimConfig, world: dict | None = None) -> list[Check]:
    """(C, beyond MODEL.md) Robots push robots: on a 30 cm face only 3-4
    robots fit side by side, so the Fig. 2a conditions 5-6 robots / 30 cm and
    every group above 5 need robots pushing robots. A second row right behind
    the first passes its force on: 3 + 3 move 6 robots' mass (980 g), 4 + 4
    move 8 robots' (1307 g), while the front row alone cannot."""
    m6, m8 = 6 * MASS_PER_ROBOT[1], 8 * MASS_PER_ROBOT[1]
    jobs = [_two_rows(3, 3, m6, 0.30, world), _two_rows(3, 0, 6 * MASS_PER_ROBOT[0], 0.30, world),
            _two_rows(4, 4, m8, 0.30, world)]
    (d6, _), (d3, _), (d8, _) = _push_many(jobs, base)
    return [
        Check(f"robots push robots: 3 + 3 behind move {m6:.3f} kg on 30 cm (m)", d6, ">= 0.5", d6 >= 0.5),
        Check(f"robots push robots: the 3 in front leave {6 * MASS_PER_ROBOT[0]:.3f} kg still (m)", d3, "< 0.01",
              d3 < 0.01),
        Check(f"robots push robots: 4 + 4 behind move {m8:.3f} kg on 30 cm (m)", d8, ">= 0.5", d8 >= 0.5),
    ]


def check_thresholds(base: SimConfig, world: dict | None = None) -> list[Check]:
    """Check 3 (second part): the least force that moves a bar."""
    c = least_moving_force(base, 0.40, 0.400, False, np.round(np.arange(0.90, 1.10001, 0.005), 4), world=world)
    e = least_moving_force(base, 0.40, 0.400, True, np.round(np.arange(0.36, 0.48001, 0.0025), 4), world=world)
    return [
        Check("least force moving a bar, centre push (x mu m g)", c, "1 +- 2%", abs(c - 1.0) <= 0.02),
        Check("least force moving a bar, end push (x mu m g)", e, f"{PIVOT:.3f} +- 3%", abs(e / PIVOT - 1.0) <= 0.03),
    ]


def check_optic_flow(base: SimConfig, world: dict | None = None) -> list[Check]:
    """Check 5: free driving reads +X ~ 1; stalled against H reads +X ~ 0."""
    cfg = base.replace(n_robots=1, walls=False)
    params = noiseless(_params(world, obj_mass=0.600))
    free = scenarios.make_bodies([[0.0, -1.0]], [-np.pi / 2], jnp.zeros(2), 0.0, cfg)  # driving away
    stall = scenarios.face_start(params, cfg, [0.0])
    bodies = stack_trees([free, stall])
    keys = jax.random.split(jax.random.key(0), 2)
    _, tr = run_batch(keys, bodies, jnp.ones(2), params, cfg, policies.CONSTANT, 100, record=True)
    plus_x = np.asarray(tr.inputs[:, 10:, 0, 11])  # skip the first steps (acceleration)
    f, s = plus_x[0].mean(), plus_x[1].mean()
    return [
        Check("optic flow +X, free driving at full speed (mean)", f, ">= 0.9", f >= 0.9),
        Check("optic flow +X, stalled against 30 cm / 600 g (mean)", s, "<= 0.05", s <= 0.05),
    ]


def check_random_scenes(base: SimConfig, n_scenes: int = 64, steps: int = 200, n_robots: int = 6,
                        world: dict | None = None, shape=None) -> list[Check]:
    """Check 6: random scenes in a walled arena under random commands stay
    finite with penetration <= 3 mm; nothing leaves the arena. With a
    ``shape`` the object is that shape and the robots start clear of it."""
    cfg = base.replace(n_robots=n_robots, walls=True, shape=shape)
    if shape is None:
        params = _params(world, success_distance=100.0, obj_mass=0.3)
        lo = 0.25
    else:
        params = shape_params(shape, world, success_distance=100.0, obj_mass=0.3)
        lo = shape.bounding_radius + float(params.robot_radius) + 0.01
    keys = jax.random.split(jax.random.key(1), n_scenes)
    radius = jax.random.uniform(jax.random.key(2), (n_scenes,), minval=lo, maxval=max(0.6, lo + 0.2))
    bodies = jax.vmap(lambda k, rad: scenarios.evolution_start(k, params, cfg, rad))(keys, radius)
    _, tr = run_batch(keys, bodies, jnp.zeros(2), params, cfg, policies.RANDOM, steps, record=True)
    finite = bool(np.all(np.isfinite(np.asarray(tr.robot_pos)))) and bool(np.all(np.isfinite(np.asarray(tr.obj_pos))))
    pen = float(np.max(np.asarray(tr.penetration)))
    inside = float(np.max(np.abs(np.asarray(tr.robot_pos)))) <= float(params.arena_half)
    return [
        Check(f"random scenes ({n_scenes} x {steps} steps): all finite", float(finite), "1", finite),
        Check("random scenes: max penetration (mm)", 1000 * pen, "<= 3", pen <= 0.003),
        Check("random scenes: robots inside the arena", float(inside), "1", inside),
    ]


def run_all(base: SimConfig | None = None, groups=(3, 4, 5, 6), world: dict | None = None) -> list[Check]:
    """Every check of MODEL.md section 6, and robots pushing robots
    (:func:`check_chains`), in the calibrated model or in ``world``
    (checked with :func:`jaxtransport.config.check_world`)."""
    base = base or SimConfig()
    world = check_world(world, by="by each check") if world else None
    return (check_pushers(base, groups, world) + check_chains(base, world) + check_thresholds(base, world)
            + check_optic_flow(base, world) + check_random_scenes(base, world=world))


# --- objects of other shapes (jaxtransport calibrate --object SPEC) -------

#: a shape's least moving forces may differ from the reference integral by
#: this much (C): the ellipsoidal limit surface, its caps from the footprint
#: (world/ground.py), against the exact distributed Coulomb friction
SHAPE_TOLERANCE = 0.08


def shape_params(shape, world: dict | None = None, **protocol):
    """:func:`default_params` for an object of ``shape``: its size along and
    across its principal axis in ``obj_length`` / ``obj_width`` (labels;
    the physics reads the shape)."""
    length, width = shapes_.size(shape)
    return default_params(obj_length=length, obj_width=width, **protocol, **(world or {}))


def push_cases(shape) -> list[tuple[str, tuple, tuple]]:
    """The probe pushes of a shape's threshold checks, in its own frame:
    ``(label, point (m), direction)``. Through the mass centre across and
    along the principal axis (exactly mu M g for every footprint), across
    the axis at both of its ends (the end push that turns the object; a
    disc: the rim push that spins it), and along the axis at the side's
    farthest point."""
    c, s = np.cos(shape.principal_angle), np.sin(shape.principal_angle)
    u, v = np.array([c, s]), np.array([-s, c])
    pts = np.concatenate(shape.outline)
    pu, pv = pts @ u, pts @ v

    def extreme(score):
        return tuple(float(x) for x in pts[int(np.argmax(score + 1e-6 * (pu + pv)))])

    cases = [("through the mass centre, across its axis", (0.0, 0.0), tuple(v)),
             ("through the mass centre, along its axis", (0.0, 0.0), tuple(u)),
             ("at the far end of its axis, across", extreme(pu), tuple(v))]
    if not shape.is_disc:
        cases.append(("at the near end of its axis, across", extreme(-pu), tuple(v)))
        cases.append(("at its farthest side point, along its axis", extreme(pv), tuple(u)))
    return cases


def least_forces(base: SimConfig, shape, mass: float, cases, factors: np.ndarray, steps: int = 40,
                 world: dict | None = None) -> list[float]:
    """The least steady force (x mu_o M g, from ``factors``) that moves an
    object of ``shape`` for each ``(label, point, direction)`` of ``cases``
    (object frame): one batch of every case x factor; moved = > 1 mm or >
    0.1 deg in ``steps`` control steps. NaN where none moves it."""
    cfg = base.replace(n_robots=1, walls=False, shape=shape)
    p0 = noiseless(shape_params(shape, world, obj_mass=mass, success_distance=100.0))
    mg = float(p0.mu_object * p0.obj_mass * p0.gravity)
    f = np.tile(np.asarray(factors, np.float64), len(cases))
    dirs = np.repeat(np.array([np.asarray(d, np.float64) / np.linalg.norm(d) for _, _, d in cases]), len(factors), 0)
    points = np.repeat(np.array([p for _, p, _ in cases], np.float64), len(factors), 0)
    k = f.size
    params = jax.tree_util.tree_map(lambda x: jnp.broadcast_to(x, (k,) + x.shape), p0)
    params = params.replace(ext_force=jnp.asarray(dirs * (f * mg)[:, None], jnp.float32),
                            ext_point=jnp.asarray(points, jnp.float32))
    far = scenarios.make_bodies([[50.0, 50.0]], [0.0], jnp.zeros(2), 0.0, cfg)  # the robot out of the way
    keys = jax.random.split(jax.random.key(0), k)
    final, _ = run_batch(keys, stack_trees([far] * k), jnp.zeros(2), params, cfg, policies.CONSTANT, steps,
                         params_batched=True)
    d = np.linalg.norm(np.asarray(final.bodies.obj_pos), axis=-1)
    moved = ((d > 1e-3) | (np.degrees(np.abs(np.asarray(final.bodies.obj_theta))) > 0.1)).reshape(len(cases), -1)
    return [float(factors[np.argmax(m)]) if m.any() else float("nan") for m in moved]


def column_line(shape, robot_radius: float):
    """Where a column of robots pushes a shape straight through its mass
    centre: ``(u, t)``, the unit direction from the mass centre out to the
    face (shape frame) and the distance (m) at which a robot on that line
    just touches the footprint. The face is the nearest one whose foot of
    the perpendicular from the mass centre lies on it, with nothing of the
    shape in the way (a disc: along -y)."""
    r = float(robot_radius)

    def touching(u):  # bisection for the distance where a robot on the ray just touches
        lo, hi = 0.0, shape.bounding_radius + r + 0.01
        for _ in range(60):
            mid = (lo + hi) / 2
            pen = np.max(shapes_.disc_contact(shape, np.array(mid * u[0]), np.array(mid * u[1]), r, np)[2])
            lo, hi = (mid, hi) if pen > 0 else (lo, mid)
        return hi

    if shape.is_disc:
        u = np.array([0.0, -1.0])
        return u, touching(u)
    best = None
    for poly in shape.parts:
        for ax, ay, bx, by, nx, ny, d in shapes_._edges(list(poly)):
            e = np.array([bx - ax, by - ay])
            length = np.linalg.norm(e)
            t = -np.dot(np.array([ax, ay]), e) / length  # the foot of the perpendicular, along the edge
            if d <= 0 or t <= 1e-6 or t >= length - 1e-6:
                continue
            u = np.array([nx, ny])
            dist = touching(u)
            if abs(dist - (d + r)) < 1e-6 and (best is None or d < best[2]):  # no other part in the way
                best = (u, dist, d)
    if best is None:
        raise ConfigError(f"{shape.spec}: no face of this shape takes a robot pushing straight through its mass centre")
    return best[0], best[1]


def _column(shape, n: int, mass: float, world: dict | None):
    """``n`` robots in a column behind each other on the line of
    :func:`column_line`, the first 1 mm off the face, all heading through
    the mass centre: a chain whose forces add straight through the centre,
    for any shape."""
    params = noiseless(shape_params(shape, world, obj_mass=mass, success_distance=100.0))
    cfg = SimConfig(n_robots=n, shape=shape)
    u, edge = column_line(shape, params.robot_radius)
    dist = edge + 0.001 + _pitch(params) * np.arange(n)
    pos = dist[:, None] * u[None]
    heading = np.full(n, np.arctan2(-u[1], -u[0]))
    return params, scenarios.explicit_start(pos, heading, params, cfg)


def check_shape(base: SimConfig, shape, groups=(2, 3, 4), world: dict | None = None, mass: float = 0.6,
                factors: np.ndarray | None = None) -> list[Check]:
    """The calibration of an object of another shape (``jaxtransport
    calibrate --object SPEC``):

    * least moving forces of :func:`push_cases` within
      ``SHAPE_TOLERANCE`` of the independent reference integral
      (:func:`jaxtransport.analysis.friction.least_force`); through the mass
      centre, within 2 % of mu M g;
    * forces add: ``n`` robots in a column straight through the mass centre
      (:func:`_column`) move 0.95 n and leave 1.05 n robots' worth still;
    * random scenes in the walled arena stay finite, overlap <= 3 mm, inside.
    """
    from jaxtransport.analysis import friction

    base = base.replace(shape=shape)
    factors = np.round(np.arange(0.30, 1.10001, 0.005), 4) if factors is None else factors
    cases = push_cases(shape)
    measured = least_forces(base, shape, mass, cases, factors, world=world)
    checks = []
    for (label, point, direction), m in zip(cases, measured):
        through = np.allclose(point, 0.0)
        ref = 1.0 if through else friction.least_force(shape, point, direction)
        tol = 0.02 if through else SHAPE_TOLERANCE
        checks.append(Check(f"least force {label} (x mu m g)", m, f"{ref:.3f} +- {100 * tol:.0f}%",
                            bool(abs(m / ref - 1.0) <= tol)))
    p = shape_params(shape, world)
    unit = float(p.push_force / (p.mu_object * p.gravity))
    jobs, names = [], []
    for n in groups:
        light, heavy = 0.95 * n * unit, 1.05 * n * unit
        jobs += [_column(shape, n, light, world), _column(shape, n, heavy, world)]
        names += [(f"forces add: a column of {n} moves {light:.3f} kg (m)", ">= 0.5"),
                  (f"forces add: a column of {n} leaves {heavy:.3f} kg still (m)", "< 0.01")]
    for (d, _), (name, req) in zip(_push_many(jobs, base), names):
        ok = d >= 0.5 if req == ">= 0.5" else d < 0.01
        checks.append(Check(name, d, req, bool(ok)))
    return checks + check_random_scenes(base, world=world, shape=shape)
