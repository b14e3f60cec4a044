"""Behavioural events, as pure functions over recorded trajectories (NumPy).

MODEL.md section 5 defines them in words; here they are made precise (C):

* **Contact episode**: a maximal run of consecutive steps in which the robot's
  surface is within 5 mm of the object (``Trace.touch_object``).
* **Face and contact point**: at every step the robot centre is expressed in
  the object frame; the face is the side of the box the centre lies beyond
  (the larger of ``|x| - L/2`` and ``|y| - W/2`` picks a short or a long
  face) and the contact point is the robot centre's coordinate along that
  face, clipped to it. Faces: 0 = long face y < 0, 1 = short face x > 0,
  2 = long face y > 0, 3 = short face x < 0.
* **Repositioning event**: a contact episode ends (last touching step ``e``)
  and the next one starts (first touching step ``s``) with ``(s - e) * dt <=
  3 s``, on the same face as the face at ``e``, at a contact point at least
  1 cm along the face from the point at ``e``.
* **Table 1 count**: repositioning events on the first long face the robot
  touches, counting events whose new episode starts before the robot first
  touches the opposite long face (or the trial ends).
* **Head-on contact**: a step in contact with the object at which the
  robot's heading is within 45 deg of the inward normal of the face it is on:
  the robot pushes into the face. The paper's robots push head-on and
  reposition; a robot that follows the object's outline with the object at
  its side touches it, but not head-on.
* **Stalemate** (groups): a trial that ends without success with robots
  touching two opposite faces of the object at its last step: the two sides
  push against each other and neither alone can move the object. For an
  object of another shape (no faces to name), two touching robots are
  *opposed* when their contact normals (from the outline to the robot
  centre) are more than ``OPPOSED_DEG`` apart (:func:`opposed_normals`); on
  the cuboid this agrees with opposite faces but at the corners, where a
  face is a matter of which side of the diagonal the centre lies.
* **Cornered** (groups, concave objects): a trial that ends without success
  with a robot touching the object from a concave pocket of its footprint
  (inside its convex hull: an L's or a T's inner corner) at its last step,
  against two faces at once (:func:`in_concave_corner`).
* **Detachment event** (groups): a robot is *engaged* when it touches the
  object or touches an engaged robot (chains of pushers, transitively). A
  detachment is a step at which an engaged robot stops being engaged while
  the object moves (it moved more than 1 mm during that control step).

Every function takes plain arrays with time as the leading axis of one trial,
or leading batch axes where noted, so hand-built trajectories test them.
"""

from __future__ import annotations

import numpy as np

from jaxtransport.config import PUSH_CONE_DEG, REPOSITION_GAP_S, REPOSITION_SHIFT  # noqa: F401 (re-exported)

MOVING_STEP = 0.001  # m: the object "moves" when it moved more than this in one step
LONG_FACES = (0, 2)
#: deg: heading within this of the face's inward normal; the same cone as the
#: non-static hand's "pushing" rule (``config.PUSH_CONE_DEG``), one number
HEAD_ON_DEG = PUSH_CONE_DEG
#: deg: two contact normals further apart than this push against each other
#: (opposite faces of a box are 180 deg apart, adjacent ones 90)
OPPOSED_DEG = 135.0


def to_local(points, origin, theta):
    """World points (..., 2) into the frame at ``origin`` rotated by ``theta``
    (NumPy; ``world.geometry.to_local`` is the jax one)."""
    d = points - origin
    c, s = np.cos(theta), np.sin(theta)
    return np.stack([c * d[..., 0] + s * d[..., 1], -s * d[..., 0] + c * d[..., 1]], -1)


def faces(robot_pos, obj_pos, obj_theta, length: float, width: float):
    """Face index and contact coordinate along that face, per step.

    ``robot_pos`` (T, 2) (or (T, N, 2) with ``obj_pos`` (T, 2) broadcast to
    every robot), ``obj_theta`` (T,). Returns ``(face int (T[, N]), along
    (T[, N]) m)``."""
    robot_pos = np.asarray(robot_pos, np.float64)
    obj_pos = np.asarray(obj_pos, np.float64)
    obj_theta = np.asarray(obj_theta, np.float64)
    if robot_pos.ndim == obj_pos.ndim + 1:
        obj_pos, obj_theta = obj_pos[..., None, :], obj_theta[..., None]
    local = to_local(robot_pos, obj_pos, obj_theta)
    hx, hy = length / 2, width / 2
    x, y = local[..., 0], local[..., 1]
    x_face = np.abs(x) - hx > np.abs(y) - hy
    face = np.where(x_face, np.where(x > 0, 1, 3), np.where(y > 0, 2, 0))
    along = np.where(x_face, np.clip(y, -hy, hy), np.clip(x, -hx, hx))
    return face.astype(np.int32), along


def episodes(touch) -> list[tuple[int, int]]:
    """Contact episodes of one robot: ``[(first step, last step), ...]`` of the
    maximal runs of True in ``touch`` (T,)."""
    t = np.asarray(touch, bool).astype(np.int8)
    d = np.diff(np.concatenate([[0], t, [0]]))
    starts = np.flatnonzero(d == 1)
    ends = np.flatnonzero(d == -1) - 1
    return list(zip(starts.tolist(), ends.tolist()))


def repositioning_events(
    touch, face, along, dt: float = 0.13, gap_s: float = REPOSITION_GAP_S, min_shift: float = REPOSITION_SHIFT
) -> list[dict]:
    """Repositioning events of one robot over one trial (all arrays (T,)).

    Each event: ``{"end": e, "start": s, "face": f, "shift": m}`` with ``e`` the
    last step of the episode that ended and ``s`` the first of the new one."""
    face = np.asarray(face)
    along = np.asarray(along)
    eps = episodes(touch)
    out = []
    for (_, e), (s, _) in zip(eps[:-1], eps[1:]):
        shift = float(abs(along[s] - along[e]))
        if (s - e) * dt <= gap_s + 1e-9 and face[s] == face[e] and shift >= min_shift:
            out.append({"end": int(e), "start": int(s), "face": int(face[e]), "shift": shift})
    return out


def first_long_side_count(touch, face, along, dt: float = 0.13, **kw) -> dict:
    """The Table 1 count for one robot and trial: repositioning events on the
    first long face touched, until the robot first touches the opposite long
    face. Returns ``{"events", "first_face", "first_touch", "other_side"}``
    (steps; ``first_face``/``first_touch`` are -1 when it never touched a long
    face, ``other_side`` is -1 when it never reached the opposite one)."""
    touch = np.asarray(touch, bool)
    face = np.asarray(face)
    on_long = touch & np.isin(face, LONG_FACES)
    if not on_long.any():
        return {"events": 0, "first_face": -1, "first_touch": -1, "other_side": -1}
    t0 = int(np.argmax(on_long))
    f = int(face[t0])
    other = touch & (face == 2 - f)
    other[: t0 + 1] = False
    t1 = int(np.argmax(other)) if other.any() else -1
    end = t1 if t1 >= 0 else len(touch)
    events = [ev for ev in repositioning_events(touch, face, along, dt, **kw) if ev["face"] == f and t0 <= ev["start"] < end]
    return {"events": len(events), "first_face": f, "first_touch": t0, "other_side": t1}


def head_on(touch, face, robot_theta, obj_theta, max_deg: float = HEAD_ON_DEG) -> np.ndarray:
    """Head-on contact per step: (T[, N]) bool from ``touch``, ``face`` (from
    :func:`faces`), ``robot_theta`` (same shape) and ``obj_theta`` (T,)
    (broadcast to every robot). The inward normal of face 0 (y < 0) points
    along the object's +y (``obj_theta + pi/2``), of face 1 along -x, of face
    2 along -y, of face 3 along +x."""
    face = np.asarray(face)
    obj_theta = np.asarray(obj_theta, np.float64)
    if face.ndim == obj_theta.ndim + 1:
        obj_theta = obj_theta[..., None]
    normal = obj_theta + 0.5 * np.pi * ((face + 1) % 4)
    cos = np.cos(np.asarray(robot_theta, np.float64) - normal)
    return np.asarray(touch, bool) & (cos >= np.cos(np.radians(max_deg)) - 1e-12)


def engaged(touch_object, touch_robot) -> np.ndarray:
    """Robots in contact with the object directly or through a chain of
    touching robots. ``touch_object`` (..., N), ``touch_robot`` (..., N, N)."""
    e = np.asarray(touch_object, bool)
    rr = np.asarray(touch_robot, bool)
    for _ in range(e.shape[-1]):
        new = e | np.any(rr & e[..., None, :], axis=-1)
        if np.array_equal(new, e):
            break
        e = new
    return e


def detachment_events(touch_object, touch_robot, obj_pos, valid=None, moving_step: float = MOVING_STEP) -> np.ndarray:
    """Detachment events per trial: (...,) counts from ``touch_object``
    (..., T, N), ``touch_robot`` (..., T, N, N), ``obj_pos`` (..., T, 2).

    ``valid`` (..., T) marks the steps that count (e.g. before the trial was
    frozen at success); default all."""
    e = engaged(touch_object, touch_robot)
    pos = np.asarray(obj_pos, np.float64)
    moved = np.linalg.norm(np.diff(pos, axis=-2), axis=-1) > moving_step  # (..., T-1): step t-1 -> t
    lost = e[..., :-1, :] & ~e[..., 1:, :] & moved[..., None]
    if valid is not None:
        lost = lost & np.asarray(valid, bool)[..., 1:, None]
    return lost.sum(axis=(-1, -2))


def path_length(obj_pos, valid=None, start=None) -> np.ndarray:
    """The distance the object's centre travelled: (...,) sums of the step
    displacements of ``obj_pos`` (..., T, 2) over the steps ``valid``
    (..., T) marks (a step counts with the step it ends at; default all).

    A trace records the pose *after* each control step, so its first row is
    already one step from the start: ``start`` (..., 2), the object's position
    before the first step, adds that first step (always valid). Without it the
    sum starts at the first recorded position (before 0.8.4 the grid's
    circling counts were taken so, missing up to ~2 cm of the path)."""
    pos = np.asarray(obj_pos, np.float64)
    step = np.linalg.norm(np.diff(pos, axis=-2), axis=-1)  # (..., T-1): step t-1 -> t
    if valid is not None:
        step = np.where(np.asarray(valid, bool)[..., 1:], step, 0.0)
    total = step.sum(axis=-1)
    if start is not None:
        total = total + np.linalg.norm(pos[..., 0, :] - np.asarray(start, np.float64), axis=-1)
    return total


def opposite_faces(touch_object, robot_pos, obj_pos, obj_theta, length, width: float) -> np.ndarray:
    """Whether robots touch two opposite faces (both long or both short) at
    one step: (...,) bool from ``touch_object`` (..., N), ``robot_pos``
    (..., N, 2), ``obj_pos`` (..., 2), ``obj_theta`` (...,) and the object
    ``length`` (scalar or (...,))."""
    length = np.asarray(length, np.float64)[..., None]
    face, _ = faces(robot_pos, obj_pos, obj_theta, length, width)
    touch = np.asarray(touch_object, bool)
    on = [np.any(touch & (face == f), axis=-1) for f in range(4)]
    return (on[0] & on[2]) | (on[1] & on[3])


def _robots_local(robot_pos, obj_pos, obj_theta) -> np.ndarray:
    """Robot centres (..., N, 2) in the object frame, from ``obj_pos`` (..., 2)
    and ``obj_theta`` (...,) broadcast over the robots."""
    return to_local(np.asarray(robot_pos, np.float64), np.asarray(obj_pos, np.float64)[..., None, :],
                    np.asarray(obj_theta, np.float64)[..., None])


def contact_normals(robot_pos, obj_pos, obj_theta, shape) -> np.ndarray:
    """Unit normals (..., N, 2), in the object frame, from the footprint of
    ``shape`` (:class:`jaxtransport.world.shapes.Shape`) to each robot centre:
    the nearest part's (``shapes.disc_contact``), from ``robot_pos`` (..., N, 2),
    ``obj_pos`` (..., 2) (the mass centre) and ``obj_theta`` (...,)."""
    from jaxtransport.world import shapes

    local = _robots_local(robot_pos, obj_pos, obj_theta)
    nx, ny, pen = shapes.disc_contact(shape, local[..., 0], local[..., 1], 0.0, np)
    nx, ny, _ = shapes.nearest_part(nx, ny, pen, np)
    return np.stack([nx, ny], -1)


def opposed_normals(touch_object, robot_pos, obj_pos, obj_theta, shape, degrees: float = OPPOSED_DEG) -> np.ndarray:
    """Whether two robots touching the object have contact normals more than
    ``degrees`` apart: (...,) bool, from ``touch_object`` (..., N) and the
    arguments of :func:`contact_normals`. The stalemate test for any shape."""
    n = contact_normals(robot_pos, obj_pos, obj_theta, shape)
    touch = np.asarray(touch_object, bool)
    dot = np.einsum("...ik,...jk->...ij", n, n)
    both = touch[..., :, None] & touch[..., None, :]
    return np.any(both & (dot < np.cos(np.radians(degrees))), axis=(-2, -1))


def in_concave_corner(touch_object, robot_pos, obj_pos, obj_theta, shape) -> np.ndarray:
    """Whether a robot touching the object sits in a concave pocket of its
    footprint (``shapes.in_pocket``): (...,) bool, arguments as
    :func:`contact_normals`'. Never, for a convex object."""
    from jaxtransport.world import shapes

    local = _robots_local(robot_pos, obj_pos, obj_theta)
    pocket = shapes.in_pocket(shape, local[..., 0], local[..., 1])
    return np.any(pocket & np.asarray(touch_object, bool), axis=-1)
