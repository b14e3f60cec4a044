"""viz/render.py: a trace drawn as PNG and GIF, saved as npz, up to the step
at which the trial succeeded."""

import numpy as np

from jaxtransport.analysis.recording import RenderConfig
from jaxtransport.config import default_params
from jaxtransport.rollout import Trace
from jaxtransport.viz import render


def _trace(T=8, n=2, done_at=5):
    t = np.arange(T, dtype=np.float32)
    robots = np.stack([np.stack([-0.3 + 0.01 * t, 0.1 * k + 0 * t], -1) for k in range(n)], 1)
    return Trace(obj_pos=np.stack([0.01 * t, 0 * t], -1), obj_theta=0 * t, robot_pos=robots,
                 robot_theta=np.zeros((T, n), np.float32), touch_object=np.ones((T, n), bool),
                 touch_robot=np.zeros((T, n, n), bool), done=t >= done_at,
                 inputs=np.full((T, n, 15), 0.5, np.float32), wheels=np.ones((T, n, 2), np.float32),
                 penetration=np.zeros(T, np.float32))


def test_valid_steps_end_at_success():
    assert render._valid_steps(_trace(done_at=5)) == 6 and render._valid_steps(_trace(done_at=99)) == 8


def test_png_gif_and_npz(tmp_path):
    tr, p, rc = _trace(), default_params(), RenderConfig(n_robots=2)
    render.save_png(tr, p, rc, str(tmp_path / "r.png"))
    render.save_gif(tr, p, rc, str(tmp_path / "r.gif"), frames=3)
    render.save_trace(tr, str(tmp_path / "t.npz"), obj_start=np.zeros(2))
    assert open(tmp_path / "r.png", "rb").read(4) == b"\x89PNG" and open(tmp_path / "r.gif", "rb").read(3) == b"GIF"
    z = np.load(tmp_path / "t.npz")
    assert set(z.files) >= {"obj_pos", "robot_pos", "inputs", "obj_start"}
    np.testing.assert_array_equal(z["robot_pos"], tr.robot_pos)
