"""The CTRNN against a plain NumPy float64 reference of equations 1-3."""

import math

import jax
import numpy as np

from jaxtransport import ctrnn


def reference(genes, inputs_seq, dt=0.13):
    g = np.asarray(genes, np.float64)
    lin = lambda x, lo, hi: lo + (hi - lo) * x  # noqa: E731
    i = 0
    w_in = lin(g[i : i + 90], -4, 4).reshape(15, 6); i += 90  # noqa: E702
    w_rec = lin(g[i : i + 36], -4, 4).reshape(6, 6); i += 36  # noqa: E702
    w_out = lin(g[i : i + 24], -4, 4).reshape(6, 4); i += 24  # noqa: E702
    tau = np.exp(lin(g[i : i + 6], math.log(0.13), math.log(100.0))); i += 6  # noqa: E702
    beta = lin(g[i : i + 6], -4, 4); i += 6  # noqa: E702
    beta_i, beta_o, gain = lin(g[i], -4, 4), lin(g[i + 1], -4, 4), lin(g[i + 2], 1, 10)
    sig = lambda x: 1 / (1 + np.exp(-x))  # noqa: E731
    y = np.zeros(6)
    out = []
    for inp in inputs_seq:
        f_in = [sig(gain * inp[j] + beta_i) for j in range(15)]
        y_new = np.zeros(6)
        for k in range(6):
            s = sum(w_in[j, k] * f_in[j] for j in range(15)) + sum(w_rec[j, k] * sig(y[j] + beta[j]) for j in range(6))
            y_new[k] = y[k] + dt / tau[k] * (-y[k] + s)
        y = y_new
        f_out = [sig(sum(w_out[j, m] * sig(y[j] + beta[j]) for j in range(6)) + beta_o) for m in range(4)]
        out.append([f_out[0] - f_out[1], f_out[2] - f_out[3]])
    return np.array(out)


def test_matches_numpy_reference():
    rng = np.random.default_rng(0)
    genes = rng.uniform(size=ctrnn.N_GENES)
    seq = rng.uniform(size=(20, 15))
    ref = reference(genes, seq)
    p = ctrnn.decode(genes)
    y = ctrnn.reset(1)[0]
    got = []
    for x in seq:
        y, w = ctrnn.step(p, y, x.astype(np.float32))
        got.append(np.asarray(w))
    np.testing.assert_allclose(np.array(got), ref, atol=2e-5)


def test_genome_layout_and_ranges():
    assert ctrnn.N_GENES == 165
    lo = ctrnn.decode(np.zeros(165))
    hi = ctrnn.decode(np.ones(165))
    assert float(lo.gain) == 1.0 and float(hi.gain) == 10.0
    np.testing.assert_allclose(lo.tau, 0.13, rtol=1e-5)
    np.testing.assert_allclose(hi.tau, 100.0, rtol=1e-5)
    assert float(lo.w_in.min()) == -4.0 and float(hi.w_out.max()) == 4.0


def test_jit_equals_eager_and_wheels_bounded():
    rng = np.random.default_rng(1)
    p = ctrnn.decode(rng.uniform(size=165))
    y = ctrnn.reset(4)
    x = rng.uniform(size=(4, 15)).astype(np.float32)
    a = ctrnn.step(p, y, x)
    b = jax.jit(ctrnn.step)(p, y, x)
    np.testing.assert_allclose(a[0], b[0], rtol=1e-6, atol=1e-6)
    np.testing.assert_allclose(a[1], b[1], rtol=1e-6, atol=1e-6)
    assert np.all(np.abs(np.asarray(a[1])) <= 1)
