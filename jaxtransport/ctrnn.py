"""The CTRNN controller of MODEL.md section 3 (paper equations 1-3).

15 sensor neurons, 6 fully recurrent internal neurons (the paper's; any
number with ``hidden``), 4 motor neurons.

* sensor:   y_i = g * I_i,  f_i = sigma(y_i + beta_I)        (one shared beta_I)
* internal: tau_i dy_i/dt = -y_i + sum_j w_ji sigma(y_j + beta_j)
            over the 15 sensor and 6 internal j, forward Euler with step dt
* motor:    y_i = sum_j w_ji sigma(y_j + beta_j) over internal j,
            f_i = sigma(y_i + beta_O)                        (shared beta_O)
* wheels:   M_L = f_16 - f_17, M_R = f_18 - f_19 in [-1, 1]

The paper prints sigma(y_i + beta_j) in the internal equation: a typo for y_j.
All functions are pure, over one genotype; vmap for populations.
"""

from __future__ import annotations

from typing import NamedTuple

import jax
import jax.numpy as jnp
import numpy as np

from jaxtransport.config import ConfigError
from jaxtransport.world.fastmath import lead_sum

N_SENSORS = 15
N_HIDDEN = 6
N_MOTORS = 4


def n_genes(hidden: int = N_HIDDEN) -> int:
    """Genes of a CTRNN with ``hidden`` internal neurons: 15 h + h^2 + 4 h
    weights, h tau, h internal beta, beta_I, beta_O, g."""
    return N_SENSORS * hidden + hidden * hidden + hidden * N_MOTORS + 2 * hidden + 3


#: the paper's network: 90 + 36 + 24 weights, 6 tau, 6 internal beta, beta_I, beta_O, g.
N_GENES = n_genes(N_HIDDEN)

# gene -> parameter mapping (C)
WEIGHT_RANGE = 4.0  # weights and biases linear to [-4, 4]
GAIN_RANGE = (1.0, 10.0)  # sensor gain g linear
TAU_RANGE = (0.13, 100.0)  # seconds, log-uniform


class CTRNNParams(NamedTuple):
    w_in: jnp.ndarray  # (15, 6) sensor -> internal
    w_rec: jnp.ndarray  # (6, 6) internal -> internal, w_rec[j, i] = w_ji
    w_out: jnp.ndarray  # (6, 4) internal -> motor
    tau: jnp.ndarray  # (6,) s
    bias: jnp.ndarray  # (6,) internal beta
    bias_in: jnp.ndarray  # () beta_I
    bias_out: jnp.ndarray  # () beta_O
    gain: jnp.ndarray  # () g


def check_genotype(g, genes: int = N_GENES) -> np.ndarray:
    """A genotype is ``genes`` (the paper's CTRNN: 165) finite genes in [0, 1]."""
    g = np.asarray(g, np.float32)
    if g.ndim == 2 and g.shape[0] == 1:
        g = g[0]
    if g.shape != (genes,):
        raise ConfigError(f"a genotype has {genes} genes, got an array of shape {g.shape}")
    if not np.all(np.isfinite(g)) or g.min() < 0 or g.max() > 1:
        raise ConfigError("genes must be finite and in [0, 1]")
    return g


def decode(genotype: jnp.ndarray, hidden: int = N_HIDDEN) -> CTRNNParams:
    """Map a genotype (n_genes(hidden), *B) of genes in [0, 1] to network
    parameters (``w_in`` (15, hidden, *B), ...; any trailing batch shape is kept)."""
    g = jnp.asarray(genotype, jnp.float32)
    rest = g.shape[1:]
    i = 0

    def take(k):
        nonlocal i
        out = g[i : i + k]
        i += k
        return out

    def lin(x, lo, hi):
        return lo + (hi - lo) * x

    w_in = lin(take(N_SENSORS * hidden), -WEIGHT_RANGE, WEIGHT_RANGE).reshape((N_SENSORS, hidden) + rest)
    w_rec = lin(take(hidden * hidden), -WEIGHT_RANGE, WEIGHT_RANGE).reshape((hidden, hidden) + rest)
    w_out = lin(take(hidden * N_MOTORS), -WEIGHT_RANGE, WEIGHT_RANGE).reshape((hidden, N_MOTORS) + rest)
    lo, hi = jnp.log(TAU_RANGE[0]), jnp.log(TAU_RANGE[1])
    tau = jnp.exp(lin(take(hidden), lo, hi))
    bias = lin(take(hidden), -WEIGHT_RANGE, WEIGHT_RANGE)
    bias_in = lin(take(1)[0], -WEIGHT_RANGE, WEIGHT_RANGE)
    bias_out = lin(take(1)[0], -WEIGHT_RANGE, WEIGHT_RANGE)
    gain = lin(take(1)[0], *GAIN_RANGE)
    assert i == n_genes(hidden) == g.shape[0], (i, g.shape)
    return CTRNNParams(w_in, w_rec, w_out, tau, bias, bias_in, bias_out, gain)


def reset(n_robots: int, hidden: int = N_HIDDEN) -> jnp.ndarray:
    """Internal neuron potentials y (n_robots, hidden), zero at the start of a trial."""
    return jnp.zeros((n_robots, hidden), jnp.float32)


def step(p: CTRNNParams, y: jnp.ndarray, inputs: jnp.ndarray, dt: float | jnp.ndarray = 0.13):
    """One Euler step of the network for any leading batch (robots).

    ``y``: (..., 6) internal potentials; ``inputs``: (..., 15) sensor readings in
    [0, 1]. Returns ``(y_next, wheels)`` with wheels (..., 2) = (M_L, M_R) in
    [-1, 1]. The motor layer reads the updated internal state.
    """
    f_in = jax.nn.sigmoid(p.gain * inputs + p.bias_in)
    f_hid = jax.nn.sigmoid(y + p.bias)
    dy = -y + f_in @ p.w_in + f_hid @ p.w_rec
    y = y + (dt / p.tau) * dy
    f_out = jax.nn.sigmoid(jax.nn.sigmoid(y + p.bias) @ p.w_out + p.bias_out)
    wheels = jnp.stack([f_out[..., 0] - f_out[..., 1], f_out[..., 2] - f_out[..., 3]], -1)
    return y, wheels


def expand(p: CTRNNParams, batched: bool) -> CTRNNParams:
    """Parameters laid out for :func:`step_minor`: each leaf gains a robot
    axis after its own axes, and a trial axis last: from a single genotype's
    decode (``batched=False``: the trial axis has length 1 and broadcasts) or
    from a decode of genotypes (165, T) (``batched=True``)."""
    if batched:
        return CTRNNParams(*(jnp.expand_dims(x, -2) for x in p))
    return CTRNNParams(*(x[..., None, None] for x in p))


def step_minor(p: CTRNNParams, y: jnp.ndarray, inputs: jnp.ndarray, dt):
    """:func:`step` with neurons first and the trial batch last (no dot
    products over tiny axes: multiply-adds vectorised over the trials).

    ``p`` from :func:`expand` (leaves (..., 1, T) or (..., 1, 1));
    ``y``: (6, N, T) internal potentials; ``inputs``: (15, N, T). Returns
    ``(y_next, wheels)`` with wheels (2, N, T) = (M_L, M_R) in [-1, 1]."""
    # sums over the presynaptic neurons written out: XLA:CPU runs a reduce
    # over a short leading axis ~10x slower than the same adds fused (1,187
    # vs 116 ns per env-step, 4 robots, 3,000 trials)
    f_in = jax.nn.sigmoid(p.gain * inputs + p.bias_in)  # (15, N, T)
    f_hid = jax.nn.sigmoid(y + p.bias)  # (6, N, T)
    net = lead_sum(p.w_in * f_in[:, None]) + lead_sum(p.w_rec * f_hid[:, None])
    y = y + (dt / p.tau) * (net - y)
    f_hid = jax.nn.sigmoid(y + p.bias)
    f_out = jax.nn.sigmoid(lead_sum(p.w_out * f_hid[:, None]) + p.bias_out)  # (4, N, T)
    return y, jnp.stack([f_out[0] - f_out[1], f_out[2] - f_out[3]])
