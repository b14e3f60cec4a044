"""Behavioural events on hand-built trajectories where the right count is known."""

import numpy as np

from jaxtransport.analysis import events


L, W = 0.30, 0.06


def _touch(T, *runs):
    t = np.zeros(T, bool)
    for a, b in runs:
        t[a : b + 1] = True
    return t


def test_episodes_are_maximal_runs():
    assert events.episodes([0, 1, 1, 0, 1]) == [(1, 2), (4, 4)]
    assert events.episodes([1, 1, 1]) == [(0, 2)]
    assert events.episodes([0, 0]) == []


def test_faces_and_contact_points():
    origin, zero = np.zeros((1, 2)), np.zeros(1)
    face, along = events.faces(np.array([[0.05, -0.1]]), origin, zero, L, W)
    assert face[0] == 0 and np.isclose(along[0], 0.05)
    face, along = events.faces(np.array([[0.2, 0.01]]), origin, zero, L, W)
    assert face[0] == 1 and np.isclose(along[0], 0.01)
    face, _ = events.faces(np.array([[-0.05, 0.08]]), origin, zero, L, W)
    assert face[0] == 2
    face, _ = events.faces(np.array([[-0.19, 0.0]]), origin, zero, L, W)
    assert face[0] == 3
    # the object turned by 90 deg: world +x is its -y side
    face, along = events.faces(np.array([[0.1, 0.02]]), origin, np.array([np.pi / 2]), L, W)
    assert face[0] == 0 and np.isclose(along[0], 0.02)
    # contact points are clipped to the face
    _, along = events.faces(np.array([[0.4, -0.1]]), origin, zero, L, W)  # beyond the corner, on face 1
    assert np.isclose(along[0], -0.03)


def _episode_pair(gap_steps, shift, face2=0, T=80):
    """Two contact episodes: steps 5-10 at x = 0 on face 0, then a second one
    starting gap_steps after step 10 at x = shift on face ``face2``."""
    s = 10 + gap_steps
    touch = _touch(T, (5, 10), (s, s + 5))
    face = np.zeros(T, int)
    face[s:] = face2
    along = np.zeros(T)
    along[s:] = shift
    return touch, face, along


def test_repositioning_event_rules():
    n = lambda *a: len(events.repositioning_events(*_episode_pair(*a)))  # noqa: E731
    assert n(5, 0.02) == 1
    assert n(5, -0.02) == 1  # either direction along the face
    assert n(5, 0.005) == 0  # moved less than 1 cm: the same contact
    assert n(23, 0.02) == 1  # 23 steps = 2.99 s: within 3 s
    assert n(24, 0.02) == 0  # 3.12 s: too late
    assert n(5, 0.02, 2) == 0  # a new episode on another face is not a repositioning
    ev = events.repositioning_events(*_episode_pair(5, 0.02))[0]
    assert ev == {"end": 10, "start": 15, "face": 0, "shift": 0.02}


def test_first_long_side_count_stops_at_the_other_side():
    T = 120
    # a short-face touch first (ignored), then face 0 with three repositionings,
    # then the opposite long face at step 60, then one more on face 0 (not counted)
    touch = _touch(T, (2, 3), (10, 14), (17, 20), (23, 26), (29, 32), (60, 65), (80, 84), (86, 90))
    face = np.zeros(T, int)
    face[2:4] = 1
    face[60:66] = 2
    along = np.zeros(T)
    for k, (a, b) in enumerate([(10, 14), (17, 20), (23, 26), (29, 32)]):
        along[a : b + 1] = 0.02 * k
    along[86:91] = 0.1
    c = events.first_long_side_count(touch, face, along)
    assert c == {"events": 3, "first_face": 0, "first_touch": 10, "other_side": 60}
    # never reaching the other side: events up to the end count
    face2 = face.copy()
    face2[60:66] = 0
    along2 = along.copy()
    along2[60:66] = along[32]
    c2 = events.first_long_side_count(touch, face2, along2)
    # 29-32 -> 60-65 is 3.6 s apart (no event); 60-65 -> 80-84 and 80-84 -> 86-90 are events
    assert c2["other_side"] == -1 and c2["events"] == 5
    assert events.first_long_side_count(np.zeros(T, bool), face, along)["first_face"] == -1


def test_head_on_by_hand():
    pi = np.pi
    touch = np.array([1, 1, 1, 1, 1, 1, 0], bool)
    # face 0 (below the object) pushed facing +y; face 2 facing -y; face 1 facing
    # -x; face 3 facing +x; then face 0 at 50 deg off the normal (a sideways
    # contact), then facing +y again but not touching
    face = np.array([0, 2, 1, 3, 0, 0, 0])
    heading = np.array([pi / 2, -pi / 2, pi, 0.0, pi / 2 + np.radians(50), pi / 2 + np.radians(44), pi / 2])
    got = events.head_on(touch, face, heading, np.zeros(7))
    assert got.tolist() == [True, True, True, True, False, True, False]
    # a robot facing away from the face it touches is not pushing
    assert not events.head_on([True], [0], [-pi / 2], [0.0])[0]
    # the object turned by 90 deg: face 0's inward normal is world -x
    assert events.head_on([True, True], [0, 0], [pi, pi / 2], [pi / 2, pi / 2]).tolist() == [True, False]
    # (T, N) robots against a (T,) object angle, and a wider cone
    two = events.head_on(np.ones((1, 2), bool), np.array([[0, 2]]), np.array([[pi / 2, pi / 2]]), np.zeros(1))
    assert two.tolist() == [[True, False]]
    assert events.head_on([True], [0], [pi / 2 + np.radians(50)], [0.0], max_deg=60.0)[0]


def test_engaged_follows_chains_of_robots():
    to = np.array([True, False, False, False])
    rr = np.zeros((4, 4), bool)
    for i, j in [(0, 1), (1, 2)]:
        rr[i, j] = rr[j, i] = True
    np.testing.assert_array_equal(events.engaged(to, rr), [True, True, True, False])
    np.testing.assert_array_equal(events.engaged(np.zeros(4, bool), rr), [False] * 4)


def test_detachments_count_losses_while_the_object_moves():
    T, N = 10, 2
    to = np.zeros((T, N), bool)
    to[:5, 0] = True  # robot 0 leaves at step 5
    to[:8, 1] = True  # robot 1 leaves at step 8
    rr = np.zeros((T, N, N), bool)
    moving = np.cumsum(np.full((T, 2), 0.01), 0)
    still = np.zeros((T, 2))
    assert events.detachment_events(to, rr, moving) == 2
    assert events.detachment_events(to, rr, still) == 0
    # only robot 1's loss happens while the object moves
    half = moving.copy()
    half[4:6] = half[4]  # no motion from step 4 to 5
    assert events.detachment_events(to, rr, half) == 1
    valid = np.arange(T) < 6  # the trial was frozen after step 5
    assert events.detachment_events(to, rr, moving, valid) == 1
    # a robot that leaves the object but keeps touching a pusher stays engaged
    to3 = to.copy()
    to3[:, 1] = True
    rr2 = rr.copy()
    rr2[:, 0, 1] = rr2[:, 1, 0] = True
    assert events.detachment_events(to3, rr, moving) == 1
    assert events.detachment_events(to3, rr2, moving) == 0
    # batched over trials
    batch = events.detachment_events(np.stack([to, to3, to3]), np.stack([rr, rr, rr2]), np.stack([moving] * 3))
    np.testing.assert_array_equal(batch, [2, 1, 0])


def test_opposite_faces_by_hand():
    """Robots touching both long faces (or both short faces) = opposed; the
    faces follow the object's rotation; a robot not touching does not count."""
    y = W / 2 + 0.037
    x = L / 2 + 0.037
    pos = np.array([[[0.0, -y], [0.05, y]],  # faces 0 and 2: opposed
                    [[0.0, -y], [0.05, -y]],  # both on face 0
                    [[x, 0.0], [-x, 0.0]],  # faces 1 and 3: opposed
                    [[0.0, -y], [0.05, y]]])  # as the first, but robot 1 not touching
    touch = np.array([[True, True], [True, True], [True, True], [True, False]])
    got = events.opposite_faces(touch, pos, np.zeros((4, 2)), np.zeros(4), L, W)
    assert got.tolist() == [True, False, True, False]
    # the object turned by 90 deg: a robot at +x of the world is beyond its face y < 0 (face 0)
    rot = events.opposite_faces(np.array([True, True]), np.array([[y, 0.0], [-y, 0.0]]), np.zeros(2),
                                np.array(np.pi / 2), L, W)
    assert bool(rot)
    # per-trial lengths: robots at (+-0.17, -0.045) lie beyond the two short faces of a 30 cm object
    # (0.02 beyond x, 0.015 beyond y) but beyond the lower long face of a 40 cm one
    two = events.opposite_faces(np.ones((2, 2), bool), np.array([[[0.17, -0.045], [-0.17, -0.045]]] * 2),
                                np.zeros((2, 2)), np.zeros(2), np.array([0.30, 0.40]), W)
    assert two.tolist() == [True, False]


def test_opposed_normals_by_hand():
    """Any shape: two touching robots whose contact normals are more than
    135 deg apart. On a box as a polygon it is opposite faces (long or short);
    on a disc, robots 150 deg apart are opposed and 120 deg apart are not; the
    object's rotation and the robots' touching count as for the faces."""
    from jaxtransport.world import shapes

    box = shapes.parse(f"box:{L},{W}", box_as_polygon=True)
    y, x = W / 2 + 0.037, L / 2 + 0.037
    pos = np.array([[[0.0, -y], [0.05, y]], [[0.0, -y], [0.05, -y]], [[x, 0.0], [-x, 0.0]],
                    [[0.0, -y], [0.05, y]], [[x, 0.0], [0.05, y]]])
    touch = np.array([[True, True], [True, True], [True, True], [True, False], [True, True]])
    got = events.opposed_normals(touch, pos, np.zeros((5, 2)), np.zeros(5), box)
    assert got.tolist() == [True, False, True, False, False]  # the last: adjacent faces, 90 deg
    assert got.tolist() == events.opposite_faces(touch, pos, np.zeros((5, 2)), np.zeros(5), L, W).tolist()
    rot = events.opposed_normals(np.array([True, True]), np.array([[y, 0.0], [-y, 0.0]]), np.zeros(2),
                                 np.array(np.pi / 2), box)
    assert bool(rot)
    disc = shapes.parse("disc:0.1")
    r = 0.1 + 0.037
    at = lambda deg: [r * np.cos(np.radians(deg)), r * np.sin(np.radians(deg))]  # noqa: E731
    pos = np.array([[at(10), at(160)], [at(10), at(130)], [at(-80), at(80)]]) + 0.5  # the object at (0.5, 0.5)
    got = events.opposed_normals(np.ones((3, 2), bool), pos, np.full((3, 2), 0.5), np.array([0.0, 0.0, 1.0]), disc)
    assert got.tolist() == [True, False, True]
    # a disc's normal is radial (here straight below the centre)
    n = events.contact_normals(np.array([[0.0, -0.3]]), np.zeros(2), np.array(0.0), disc)
    np.testing.assert_allclose(n, [[0.0, -1.0]], atol=1e-12)


def test_opposed_normals_is_opposite_faces_on_random_box_contacts():
    """On a box, away from the corners (where a face is a matter of the
    diagonal), the normals' test and the faces' test agree on random
    contacts of random groups."""
    from jaxtransport.world import shapes

    box = shapes.parse(f"box:{L},{W}", box_as_polygon=True)
    rng = np.random.default_rng(3)
    face = rng.integers(0, 4, (500, 5))
    along = rng.uniform(-0.9, 0.9, (500, 5))
    off = 0.037 + rng.uniform(0, 0.005, (500, 5))
    lx = np.where(face % 2 == 1, np.where(face == 1, 1, -1) * (L / 2 + off), along * L / 2)
    ly = np.where(face % 2 == 0, np.where(face == 2, 1, -1) * (W / 2 + off), along * W / 2)
    theta = rng.uniform(-np.pi, np.pi, 500)
    c, s = np.cos(theta)[:, None], np.sin(theta)[:, None]
    centre = rng.uniform(-1, 1, (500, 2))
    pos = np.stack([c * lx - s * ly, s * lx + c * ly], -1) + centre[:, None]
    touch = rng.uniform(size=(500, 5)) < 0.5
    want = events.opposite_faces(touch, pos, centre, theta, L, W)
    assert 50 < want.sum() < 450
    np.testing.assert_array_equal(events.opposed_normals(touch, pos, centre, theta, box), want)


def test_in_concave_corner_by_hand():
    """A robot touching the L from its inner corner (inside the convex hull,
    outside the footprint) is cornered; one on an outer face, one in the
    corner but not touching, and any robot at a convex object, are not."""
    from jaxtransport.world import shapes

    ell = shapes.parse("l-shape:0.3,0.2,0.06")
    # the bar spans x -0.112..0.188 at y -0.062..-0.002, the leg x -0.112..-0.052 up to y 0.138: the inner
    # corner is at (-0.052, -0.002), and a robot (radius 0.037) against both inner faces has its centre at
    wedged = [-0.052 + 0.037, -0.002 + 0.037]
    outside = [0.188 + 0.037, -0.03]  # against the bar's end
    above_hull = [0.1, 0.1]  # beyond the hull's edge from the bar's end to the leg's top: no pocket
    assert shapes.in_pocket(ell, *np.array([wedged, outside, above_hull]).T).tolist() == [True, False, False]
    pos = np.array([[wedged, outside], [outside, outside], [wedged, outside]])
    touch = np.array([[True, True], [True, True], [False, True]])
    got = events.in_concave_corner(touch, pos, np.zeros((3, 2)), np.zeros(3), ell)
    assert got.tolist() == [True, False, False]
    for convex in ("disc:0.1", "polygon:0.2,0;-0.1,0.15;-0.1,-0.12", f"box:{L},{W}"):
        s = shapes.parse(convex, box_as_polygon=True)
        assert not events.in_concave_corner(np.ones((1, 2), bool), pos[:1], np.zeros((1, 2)), np.zeros(1), s).any()


def test_path_length_by_hand():
    """Half a circle of radius 0.5 m in 200 steps: pi / 2 m travelled, 0 m
    net along it for a full circle; steps after ``valid`` ends do not count;
    leading axes are trials."""
    t = np.linspace(0.0, np.pi, 201)
    half = 0.5 * np.stack([np.cos(t), np.sin(t)], -1)
    full = 0.5 * np.stack([np.cos(2 * t), np.sin(2 * t)], -1)
    got = events.path_length(np.stack([half, full]))
    np.testing.assert_allclose(got, [np.pi / 2, np.pi], rtol=1e-4)
    assert np.linalg.norm(full[-1] - full[0]) < 1e-9
    valid = np.arange(201) <= 100  # the trial froze after step 100: a quarter circle
    np.testing.assert_allclose(events.path_length(half, valid), np.pi / 4, rtol=1e-4)
    np.testing.assert_allclose(events.path_length(np.zeros((3, 5, 2))), 0.0)


def test_path_length_counts_the_first_step_from_start():
    """A trace's first row is the pose after the first control step: with the
    start given, that step counts too (1 cm + 1 cm + 2 cm here, 3 cm without
    it), per trial of a batch, and ``valid`` still cuts the steps after the
    trial ended (the first step always counts)."""
    pos = np.array([[0.01, 0.0], [0.02, 0.0], [0.02, 0.02]])
    np.testing.assert_allclose(events.path_length(pos), 0.03)
    np.testing.assert_allclose(events.path_length(pos, start=np.zeros(2)), 0.04)
    batch = np.stack([pos, pos + 1.0])
    starts = np.array([[0.0, 0.0], [1.0, 0.98]])  # second trial: 2 cm up, then the same path
    got = events.path_length(batch, start=starts)
    np.testing.assert_allclose(got, [0.04, 0.03 + np.hypot(0.01, 0.02)])
    valid = np.array([[True, True, False], [True, False, False]])
    np.testing.assert_allclose(events.path_length(batch, valid, starts), [0.02, np.hypot(0.01, 0.02)])
