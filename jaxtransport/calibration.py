"""The calibration checks of MODEL.md section 6, with scripted pushers.

Each check returns a :class:`Check` (name, measured, required, pass). The
same functions back ``jaxtransport calibrate`` and the test suite.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import jax
import jax.numpy as jnp
import numpy as np

from jaxtransport.config import MASS_PER_ROBOT, SimConfig, SimParams, default_params, noiseless
from jaxtransport import policies, scenarios
from jaxtransport.rollout import run_batch
from jaxtransport.world.physics import Bodies

STEPS_60S = 462  # 60 s of 0.13 s control steps
PIVOT = math.sqrt(2.0) - 1.0  # least end-push force of a thin bar / (mu m g)


class Check(NamedTuple):
    name: str
    measured: float
    required: str
    passed: bool

    def as_dict(self) -> dict:
        return {"name": self.name, "measured": float(self.measured), "required": self.required, "pass": bool(self.passed)}


def _push(params: SimParams, cfg: SimConfig, bodies: Bodies, steps: int = STEPS_60S, command=(1.0, 1.0)):
    """Scripted pushers: every robot drives both wheels at ``command`` for ``steps``.

    ``bodies`` has a leading batch axis. Returns (displacement (B,) m,
    |rotation| (B,) deg, final states)."""
    batch = bodies.obj_pos.shape[0]
    keys = jax.random.split(jax.random.key(0), batch)
    final, _ = run_batch(keys, bodies, jnp.asarray(command, jnp.float32), params, cfg, policies.CONSTANT, steps)
    disp = np.linalg.norm(np.asarray(final.bodies.obj_pos - final.obj_start), axis=-1)
    rot = np.degrees(np.abs(np.asarray(final.bodies.obj_theta - bodies.obj_theta)))
    return disp, rot, final


def _stack(*bodies: Bodies) -> Bodies:
    return jax.tree_util.tree_map(lambda *x: jnp.stack(x), *bodies)


def _single(base: SimConfig, length: float, mass: float, offsets, sim_kwargs=None):
    cfg = base.replace(n_robots=1, walls=False)
    params = noiseless(default_params(obj_length=length, obj_mass=mass, success_distance=100.0, **(sim_kwargs or {})))
    bodies = _stack(*[scenarios.face_start(params, cfg, [o]) for o in offsets])
    return params, cfg, bodies


def check_single_robot(base: SimConfig) -> list[Check]:
    """Checks 1-3 with one scripted pusher (L, H, R)."""
    out = []
    params, cfg, b = _single(base, 0.30, 0.150, [0.0])
    d, _, _ = _push(params, cfg, b)
    out.append(Check("L: 30 cm / 150 g, centre push, displacement (m)", d[0], ">= 0.3", d[0] >= 0.3))

    offs = [0.0, 0.075, 0.15]
    params, cfg, b = _single(base, 0.30, 0.600, offs)
    d, rot, _ = _push(params, cfg, b)
    out.append(Check("H: 30 cm / 600 g, centre/quarter/end push, max displacement (m)", d.max(), "< 0.01", d.max() < 0.01))
    out.append(Check("H: 30 cm / 600 g, centre/quarter/end push, max rotation (deg)", rot.max(), "< 2", rot.max() < 2.0))

    params, cfg, b = _single(base, 0.40, 0.400, [0.20, 0.0])
    d, rot, _ = _push(params, cfg, b)
    out.append(Check("R: 40 cm / 400 g, end push, rotation (deg)", rot[0], ">= 20", rot[0] >= 20.0))
    out.append(Check("R: 40 cm / 400 g, centre push, displacement (m)", d[1], "< 0.01", d[1] < 0.01))
    return out


def least_moving_force(base: SimConfig, length: float, mass: float, at_end: bool, factors: np.ndarray, steps: int = 40):
    """The least steady force (as a multiple of mu_o m g) in ``factors`` that
    moves a bar: applied perpendicular to its long axis at its centre or at one
    end, for ``steps`` control steps; moved = > 1 mm or > 0.1 deg. NaN if none."""
    cfg = base.replace(n_robots=1, walls=False)
    p0 = noiseless(default_params(obj_length=length, obj_mass=mass, success_distance=100.0))
    mg = float(p0.mu_object * p0.obj_mass * p0.gravity)
    point = jnp.array([length / 2 if at_end else 0.0, 0.0])

    def one(fac):
        params = p0.replace(ext_force=jnp.stack([0.0, fac * mg]), ext_point=point)
        far = scenarios.make_bodies([[50.0, 50.0]], [0.0], jnp.zeros(2), 0.0, cfg)
        key = jax.random.key(0)
        b = jax.tree_util.tree_map(lambda x: x[None], far)
        final, _ = run_batch(key[None], b, jnp.zeros(2), params, cfg, policies.CONSTANT, steps)
        return jnp.linalg.norm(final.bodies.obj_pos[0]), jnp.abs(final.bodies.obj_theta[0])

    d, th = jax.jit(jax.vmap(one))(jnp.asarray(factors, jnp.float32))
    moved = (np.asarray(d) > 1e-3) | (np.degrees(np.asarray(th)) > 0.1)
    return float(factors[np.argmax(moved)]) if moved.any() else float("nan")


def check_thresholds(base: SimConfig) -> list[Check]:
    """Check 3 (second part): the least force that moves a bar."""
    c = least_moving_force(base, 0.40, 0.400, False, np.round(np.arange(0.90, 1.10001, 0.005), 4))
    e = least_moving_force(base, 0.40, 0.400, True, np.round(np.arange(0.36, 0.48001, 0.0025), 4))
    return [
        Check("least force moving a bar, centre push (x mu m g)", c, "1 +- 2%", abs(c - 1.0) <= 0.02),
        Check("least force moving a bar, end push (x mu m g)", e, f"{PIVOT:.3f} +- 3%", abs(e / PIVOT - 1.0) <= 0.03),
    ]


def _row(base: SimConfig, n_push: int, mass: float, length: float):
    cfg = base.replace(n_robots=n_push, walls=False)
    params = noiseless(default_params(obj_length=length, obj_mass=mass, success_distance=100.0))
    pitch = 2 * float(params.robot_radius) + 0.002
    offsets = (np.arange(n_push) - (n_push - 1) / 2) * pitch
    return params, cfg, _stack(scenarios.face_start(params, cfg, offsets))


def check_forces_add(base: SimConfig, groups=(3, 4, 5, 6)) -> list[Check]:
    """Check 4: N robots side by side move 0.95 N F_r/(mu g) and not 1.05 N F_r/(mu g);
    for N = 3..6 also N - 1 robots leave N*150 g still and N robots move N*163.3 g."""
    out = []
    p = default_params()
    unit = float(p.push_force / (p.mu_object * p.gravity))  # kg one robot can just move
    pitch = 2 * float(p.robot_radius) + 0.002
    for n in groups:
        length = n * pitch + 0.06
        light, heavy = 0.95 * n * unit, 1.05 * n * unit
        d_light = _push(*_row(base, n, light, length))[0][0]
        d_heavy = _push(*_row(base, n, heavy, length))[0][0]
        out.append(Check(f"forces add: {n} robots move {light:.3f} kg (m)", d_light, ">= 0.5", d_light >= 0.5))
        out.append(Check(f"forces add: {n} robots leave {heavy:.3f} kg still (m)", d_heavy, "< 0.01", d_heavy < 0.01))
        if 3 <= n <= 6:
            m_still, m_move = n * MASS_PER_ROBOT[0], n * MASS_PER_ROBOT[1]
            d_still = _push(*_row(base, n - 1, m_still, length))[0][0]
            d_move = _push(*_row(base, n, m_move, length))[0][0]
            out.append(Check(f"{n - 1} robots leave {m_still:.3f} kg still (m)", d_still, "< 0.01", d_still < 0.01))
            out.append(Check(f"{n} robots move {m_move:.3f} kg (m)", d_move, ">= 0.5", d_move >= 0.5))
    return out


def check_optic_flow(base: SimConfig) -> list[Check]:
    """Check 5: free driving reads +X ~ 1; stalled against H reads +X ~ 0."""
    cfg = base.replace(n_robots=1, walls=False)
    params = noiseless(default_params(obj_mass=0.600))
    free = scenarios.make_bodies([[0.0, -1.0]], [-np.pi / 2], jnp.zeros(2), 0.0, cfg)  # driving away
    stall = scenarios.face_start(params, cfg, [0.0])
    bodies = _stack(free, stall)
    keys = jax.random.split(jax.random.key(0), 2)
    _, tr = run_batch(keys, bodies, jnp.ones(2), params, cfg, policies.CONSTANT, 100, record=True)
    plus_x = np.asarray(tr.inputs[:, 10:, 0, 11])  # skip the first steps (acceleration)
    f, s = plus_x[0].mean(), plus_x[1].mean()
    return [
        Check("optic flow +X, free driving at full speed (mean)", f, ">= 0.9", f >= 0.9),
        Check("optic flow +X, stalled against 30 cm / 600 g (mean)", s, "<= 0.05", s <= 0.05),
    ]


def check_random_scenes(base: SimConfig, n_scenes: int = 64, steps: int = 200, n_robots: int = 6) -> list[Check]:
    """Check 6: random scenes in a walled arena under random commands stay
    finite with penetration <= 3 mm; nothing leaves the arena."""
    cfg = base.replace(n_robots=n_robots, walls=True)
    params = default_params(success_distance=100.0, obj_mass=0.3)
    keys = jax.random.split(jax.random.key(1), n_scenes)
    radius = jax.random.uniform(jax.random.key(2), (n_scenes,), minval=0.25, maxval=0.6)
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


def run_all(base: SimConfig | None = None, groups=(3, 4, 5, 6)) -> list[Check]:
    """Every check of MODEL.md section 6."""
    base = base or SimConfig()
    return (
        check_single_robot(base)
        + check_thresholds(base)
        + check_forces_add(base, groups)
        + check_optic_flow(base)
        + check_random_scenes(base)
    )
