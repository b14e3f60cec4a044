"""Configuration: static shapes and counts, traced physical parameters.

Two tiers, as in Jax2D:

* :class:`SimConfig` is static and hashable: everything that fixes an array
  shape or a loop length (number of robots, substeps, solver iterations,
  friction grid, walls on/off). Changing it recompiles.
* :class:`SimParams` is a pytree of float32 scalars (and two 2-vectors): the
  physical quantities of MODEL.md (masses, sizes, frictions, push force, noise,
  dt). They are traced, so trials can be vmapped over different objects.

Every value is marked as in MODEL.md: S = stated in the paper, D = derived
from it, C = an engineering choice (configurable default).
"""

from __future__ import annotations

import dataclasses
import math

import jax
import jax.numpy as jnp
import numpy as np

from jaxtransport.struct import pytree_dataclass

GRAVITY = 9.81  # m/s^2
#: F_r / (mu_o * g) in kg (D): the paper's facts bound it to (0.166, 0.180).
PUSH_FORCE_RATIO = 0.175
#: Object mass per robot for the evaluation grid (D): 600 g / 4 and 980 g / 6.
MASS_PER_ROBOT = (0.150, 0.980 / 6.0)
#: Object lengths of the evaluation grid in m (S); the Fig. 2a trial set of
#: evolution draws from them too, so they live here, below both.
OBJECT_LENGTHS = (0.30, 0.40)


#: Ground-friction models of the object (``SimConfig.ground``).
GROUND_MODELS = ("ellipse", "points")
#: when the non-static test's hand pushes (``SimConfig.counter_rule``)
COUNTER_RULES = ("pushing", "touching")
#: a robot pushes the object when it heads within this angle of the contact
#: normal (C; also the cone of ``analysis.events.head_on``)
PUSH_CONE_DEG = 45.0
#: (C) a repositioning event (``analysis.events``): the new contact episode
#: starts within this many s of the last one's end ...
REPOSITION_GAP_S = 3.0
#: ... at least this many m along the same face
REPOSITION_SHIFT = 0.01
#: Torque cap of the ellipsoidal limit surface / (mu_o m g * half length) (C):
#: 1 / sqrt(2 + 2 sqrt 2) makes the end-push threshold of a thin bar exactly
#: (sqrt 2 - 1) mu_o m g, as distributed friction gives (the exact torque
#: cap of a thin bar, 1/2, would overestimate it by 8 %: MODEL.md section 7).
GROUND_TORQUE = 1.0 / math.sqrt(2.0 + 2.0 * math.sqrt(2.0))


#: The largest group the simulator, the evaluation commands and the trial
#: sets take (C): robot-robot contacts and IR rays run over all pairs, so a
#: step costs ~N^2 (docs/performance.md has the 64-robot step).
MAX_ROBOTS = 64


class ConfigError(ValueError):
    """An invalid configuration or an impossible scene (exit code 2 in the CLI)."""


@dataclasses.dataclass(frozen=True)
class SimConfig:
    """Static simulator configuration (hashable; fixes shapes and loop counts)."""

    n_robots: int = 4
    #: physics substeps per 0.13 s control step (C), and sequential-impulse
    #: passes per substep (C). Chosen from the calibration margins of
    #: ``jaxtransport calibrate`` (docs/MODEL.md, "Solver budget"): 4 x 3
    #: passes every check of MODEL.md section 6 with the ellipsoidal ground
    #: friction and warm starting.
    substeps: int = 4
    iterations: int = 2
    #: ground friction of the object (C): "ellipse" (default), an ellipsoidal
    #: limit surface solved exactly per pass (a stick test plus a few Newton
    #: steps on one scalar, no sweep over points), its torque cap set so that
    #: a thin bar's end-push threshold is exactly (sqrt 2 - 1) mu m g; or
    #: "points", the reference model: Coulomb friction distributed over a
    #: ``friction_nx x friction_ny`` grid of footprint points, projected
    #: Gauss-Seidel over the points (exact thresholds at every push point,
    #: ~3x slower per pass). See docs/MODEL.md, "Ground friction".
    ground: str = "ellipse"
    #: the "points" model's grid along the object's length and width (C):
    #: 16 x 1 gives the pivot threshold 0.415 mu m g (thin bar: 0.414).
    friction_nx: int = 16
    friction_ny: int = 1
    #: the "points" model's Gauss-Seidel sweeps over the points per pass (C);
    #: a ``shape``'s ~45-point grid needs >= 4 (refused below).
    friction_passes: int = 1
    #: Newton steps of the "ellipse" model's prox per pass (C): converged to
    #: float32 rounding in 2-3 (tests/world/test_ground.py).
    newton_steps: int = 3
    #: after the passes, robot-object and robot-robot contacts once more, then
    #: the ground (C): keeps a pusher from closing in on a sliding object
    #: (docs/MODEL.md section 8, "Solver budget").
    final_contacts: bool = True
    #: walled square arena (evaluation) or boundless plane (evolution).
    walls: bool = False
    #: unroll the solver passes inside a substep (a Python loop) instead of a
    #: ``fori_loop`` (C). None (default): decided per compiled call from the
    #: trials per device (``parallel.UNROLL_MIN_TRIALS``).
    unroll: bool | None = None
    #: the non-static test of Table 1: a hand pushes the object against the
    #: heading of the robots pushing it (``SimParams.counter_force``).
    counter_push: bool = False
    #: when the hand pushes (C): "pushing" (default since 0.8.13): while a
    #: robot pushes the object, i.e. touches it head-on (heading within 45 deg
    #: of the contact normal) and drives forward, as the paper's experimenter
    #: moved the object "while the robot pushes"; "touching" (before 0.8.13):
    #: while a robot touches it in any way, so the object chases a robot that
    #: backs off or drives along it, and every brief touch it forces counts
    #: towards the repositioning events of the non-static test.
    counter_rule: str = "pushing"
    #: the object's footprint (:class:`jaxtransport.world.shapes.Shape`:
    #: a disc, a convex polygon or convex parts); None (default): the
    #: paper's cuboid, its length and width the traced ``obj_length`` and
    #: ``obj_width``
    shape: object = None

    def validate(self) -> "SimConfig":
        checks = [
            (self.n_robots >= 1, f"n_robots must be >= 1, got {self.n_robots}"),
            (self.n_robots <= MAX_ROBOTS, f"n_robots must be <= {MAX_ROBOTS}, got {self.n_robots}"),
            (self.substeps >= 1, f"substeps must be >= 1, got {self.substeps}"),
            (self.iterations >= 1, f"iterations must be >= 1, got {self.iterations}"),
            (self.friction_nx >= 1 and self.friction_ny >= 1, "friction grid must be at least 1 x 1"),
            (self.friction_passes >= 1, "friction_passes must be >= 1"),
            (self.newton_steps >= 1, "newton_steps must be >= 1"),
            (self.ground in GROUND_MODELS, f"ground must be one of {', '.join(GROUND_MODELS)}, got {self.ground!r}"),
            (self.unroll in (None, True, False), f"unroll must be None, True or False, got {self.unroll!r}"),
            (self.counter_rule in COUNTER_RULES,
             f"counter_rule must be one of {', '.join(COUNTER_RULES)}, got {self.counter_rule!r}"),
        ]
        checks.append((self.shape is None or hasattr(self.shape, "parts"),
                       f"shape must be None or a Shape, got {type(self.shape).__name__}"))
        checks.append((self.ground != "points" or self.shape is None or self.friction_passes >= 4,
                       f"the points ground model needs friction_passes >= 4 on a shape, got {self.friction_passes} "
                       "(fewer leave the least moving forces up to 17 % low; docs/MODEL.md section 10)"))
        for ok, msg in checks:
            if not ok:
                raise ConfigError(msg)
        return self

    def replace(self, **changes) -> "SimConfig":
        return dataclasses.replace(self, **changes).validate()


@pytree_dataclass
class SimParams:
    """Traced physical parameters (SI units). All fields are float32 arrays."""

    dt: jnp.ndarray  # s, control step (S: 0.13)
    gravity: jnp.ndarray  # m/s^2
    robot_radius: jnp.ndarray  # m (e-puck: 0.037)
    robot_mass: jnp.ndarray  # kg (e-puck: 0.15)
    wheel_base: jnp.ndarray  # m (e-puck: 0.053)
    v_max: jnp.ndarray  # m/s, max wheel speed (e-puck: 0.128)
    push_force: jnp.ndarray  # N, traction limit F_r (D: 0.175 * mu_o * g)
    lateral_force: jnp.ndarray  # N, sideways wheel-grip limit (C: = F_r)
    mu_object: jnp.ndarray  # object-floor Coulomb coefficient (C: 0.5)
    mu_contact: jnp.ndarray  # body-body contact friction (C: 0.7)
    ground_torque: jnp.ndarray  # ellipse model: torque cap / (mu_o m g * obj_length / 2) (C: GROUND_TORQUE)
    obj_length: jnp.ndarray  # m (S: 0.30 evolution; 0.30 / 0.40 evaluation)
    obj_width: jnp.ndarray  # m (S: 0.06)
    obj_mass: jnp.ndarray  # kg (S: 0.600 evolution)
    arena_half: jnp.ndarray  # m, half side of the walled arena (S: 1.1)
    ir_range: jnp.ndarray  # m, IR reading falls to 0 here (C: 0.05)
    ir_noise: jnp.ndarray  # uniform +- (C: 0.05)
    camera_fov: jnp.ndarray  # rad, horizontal field of view (C: 56 deg)
    camera_noise: jnp.ndarray  # uniform +- (C: 0.05)
    flow_noise: jnp.ndarray  # uniform +- (S: 0.025)
    motor_noise: jnp.ndarray  # relative, wheel * (1 + U[-a, a]) (C: 0.1)
    success_distance: jnp.ndarray  # m, trial ends when the object moved this far
    ext_force: jnp.ndarray  # (2,) N, steady probe force on the object (world frame)
    ext_point: jnp.ndarray  # (2,) m, its point of application (object frame)
    counter_force: jnp.ndarray  # N, the hand's push in the non-static test (SimConfig.counter_push)
    counter_speed: jnp.ndarray  # m/s, the hand pushes while the object moves slower than this
    baumgarte: jnp.ndarray  # fraction of penetration removed per substep (C: 0.2)
    slop: jnp.ndarray  # m, penetration allowed without correction (C: 0.5 mm)


def default_params(**overrides) -> SimParams:
    """Parameters of the evolution scene (MODEL.md sections 1-2), with overrides.

    ``push_force`` defaults to ``PUSH_FORCE_RATIO * mu_object * g`` using the
    (possibly overridden) ``mu_object``; ``lateral_force`` defaults to
    ``push_force``.
    """
    unknown = set(overrides) - {f.name for f in dataclasses.fields(SimParams)}
    if unknown:
        raise ConfigError(f"unknown parameter(s): {', '.join(sorted(unknown))}")
    mu_o = float(overrides.get("mu_object", 0.5))
    push = float(overrides.get("push_force", PUSH_FORCE_RATIO * mu_o * GRAVITY))
    values = dict(
        dt=0.13,
        gravity=GRAVITY,
        robot_radius=0.037,
        robot_mass=0.15,
        wheel_base=0.053,
        v_max=0.128,
        push_force=push,
        lateral_force=push,
        mu_object=mu_o,
        mu_contact=0.7,
        ground_torque=GROUND_TORQUE,
        obj_length=0.30,
        obj_width=0.06,
        obj_mass=0.600,
        arena_half=1.1,
        ir_range=0.05,
        ir_noise=0.05,
        camera_fov=math.radians(56.0),
        camera_noise=0.05,
        flow_noise=0.025,
        motor_noise=0.1,
        success_distance=2.0,
        ext_force=(0.0, 0.0),
        ext_point=(0.0, 0.0),
        counter_force=0.0,
        counter_speed=0.05,
        baumgarte=0.2,
        slop=0.0005,
    )
    values.update(overrides)
    values["push_force"] = push
    values["lateral_force"] = overrides.get("lateral_force", push)
    params = SimParams(**{k: jnp.asarray(v, jnp.float32) for k, v in values.items()})
    validate_params(params)
    return params


#: The SimParams fields a protocol sets itself (the object and when a trial
#: ends): evolution and evaluation take them from their own options, so a
#: world override may not change them.
PROTOCOL_FIELDS = ("obj_length", "obj_mass", "success_distance")


def check_world(world: dict | None, by: str = "by the protocol") -> dict:
    """``world`` (SimParams field -> number, overriding :func:`default_params`:
    a changed world for a sensitivity study or an evolution in it) checked:
    scalar fields only, none of ``PROTOCOL_FIELDS`` (set ``by`` ...), a valid
    world (unknown names and non-physical values raise ConfigError). Returns
    it as a dict of floats, sorted by name."""
    world = dict(world or {})
    fixed = sorted(set(world) & set(PROTOCOL_FIELDS))
    if fixed:
        raise ConfigError(f"{', '.join(fixed)} is set {by}, not by a world override")
    ref = default_params()
    unknown = sorted(set(world) - {f.name for f in dataclasses.fields(SimParams)})
    if unknown:
        raise ConfigError(f"unknown parameter(s): {', '.join(unknown)}")
    vector = [k for k in world if np.ndim(getattr(ref, k)) != 0 or np.ndim(world[k]) != 0]
    if vector:
        raise ConfigError(f"only scalar world parameters can be changed, not {', '.join(vector)}")
    try:
        world = {k: float(world[k]) for k in sorted(world)}
    except (TypeError, ValueError):
        raise ConfigError(f"world parameters must be numbers, got {world}") from None
    default_params(**world)  # raises on non-physical values
    return world


def world_text(world: dict) -> str:
    """A world override as printed and written: ``"mu_contact = 0.35, ..."``."""
    return ", ".join(f"{k} = {v:g}" for k, v in world.items())


def noiseless(params: SimParams) -> SimParams:
    """The same parameters with every sensor and motor noise set to zero."""
    z = jnp.zeros((), jnp.float32)
    return params.replace(ir_noise=z, camera_noise=z, flow_noise=z, motor_noise=z)


def validate_params(params: SimParams) -> None:
    """Refuse non-physical values (eagerly, on concrete parameters)."""
    positive = [
        "dt",
        "robot_radius",
        "robot_mass",
        "wheel_base",
        "v_max",
        "push_force",
        "obj_length",
        "obj_width",
        "obj_mass",
        "arena_half",
        "ir_range",
        "camera_fov",
        "success_distance",
        "ground_torque",
    ]
    nonneg = [
        "gravity",
        "lateral_force",
        "mu_object",
        "mu_contact",
        "ir_noise",
        "camera_noise",
        "flow_noise",
        "motor_noise",
        "baumgarte",
        "slop",
        "counter_force",
        "counter_speed",
    ]
    if any(isinstance(getattr(params, f.name), jax.core.Tracer) for f in dataclasses.fields(params)):
        return  # traced values: validated where they were made concrete
    for name in positive:
        v = np.asarray(getattr(params, name))
        if not np.all(np.isfinite(v)) or not np.all(v > 0):
            raise ConfigError(f"{name} must be positive and finite, got {v.tolist()}")
    for name in nonneg:
        v = np.asarray(getattr(params, name))
        if not np.all(np.isfinite(v)) or not np.all(v >= 0):
            raise ConfigError(f"{name} must be non-negative and finite, got {v.tolist()}")
    if np.any(np.asarray(params.wheel_base) > 2 * np.asarray(params.robot_radius)):
        raise ConfigError("wheel_base must not exceed the robot diameter")
