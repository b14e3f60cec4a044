"""The brax environment: the same trial as the rest of the project, rewards
that sum to the paper's fitness, brax's wrappers, and brax's trainers.
Skipped without brax (``pip install -e ".[brax]"``)."""

import jax
import jax.numpy as jnp
import numpy as np
import pytest

pytest.importorskip("brax")

from brax import envs as brax_envs  # noqa: E402

from jaxtransport import policies, scenarios  # noqa: E402
from jaxtransport.config import ConfigError  # noqa: E402
from jaxtransport.envs import TransportEnv, make_es_networks, make_ppo_networks  # noqa: E402
from jaxtransport.fitness import fitness_components  # noqa: E402
from jaxtransport.rollout import run_trial  # noqa: E402


def _ctrnn_run(env, genotype, s0, steps):
    """A CTRNN stepped through ``env`` from the state ``s0``: the final state
    and every step's (observation, reward)."""
    th = policies.CTRNN.prepare(jnp.asarray(genotype), False)
    n = env.cfg.n_robots

    def body(carry, _):
        state, y = carry
        x = state.obs.reshape(n, 15).T[..., None]
        y, cmd = policies.CTRNN.act(th, y, x, None, env.params.dt)
        state = env.step(state, cmd[..., 0].T.reshape(-1))
        return (state, y), (state.obs, state.reward)

    (s, _), per_step = jax.lax.scan(body, (s0, policies.CTRNN.init(th, n, (1,))), None, steps)
    return s, per_step


def _ctrnn_episode(env, genotype, key, steps):
    s0 = env.reset(key)
    s, (_, rewards) = _ctrnn_run(env, genotype, s0, steps)
    return s0, s, rewards

def test_ctrnn_through_the_env_is_the_projects_trial():
    env = TransportEnv(n_robots=3, episode_steps=200)
    g = jax.random.uniform(jax.random.key(7), (165,))
    key = jax.random.key(11)
    s0, s, rewards = jax.jit(lambda k: _ctrnn_episode(env, g, k, 60))(key)
    k_pose, k_noise = jax.random.split(key)
    bodies = scenarios.evolution_start(k_pose, env.params, env.cfg)
    final, _ = run_trial(k_noise, bodies, g, env.params, env.cfg, policies.CTRNN, 60)
    w = s.pipeline_state.world
    np.testing.assert_allclose(w.rx[:, 0], final.bodies.robot_pos[:, 0], atol=2e-5)
    np.testing.assert_allclose(w.oy[0], final.bodies.obj_pos[1], atol=2e-5)
    # the return is F_e - f1(0); f1(0) = N / 2 on the 0.5 m circle
    f = fitness_components(final, 200)
    assert abs(float(rewards.sum()) - float(f[0] + f[1] - f[2] - 1.5)) < 1e-4
    assert float(s0.metrics["f1"]) == pytest.approx(1.5, abs=1e-5)
    assert s.obs.shape == (45,) and float(s.pipeline_state.t) == 60 and float(s.metrics["f3"]) == pytest.approx(0.3)


def test_done_at_the_step_limit_and_at_success():
    env = TransportEnv(n_robots=2, episode_steps=3)
    s = env.reset(jax.random.PRNGKey(0))  # old-style keys too
    for _ in range(3):
        assert float(s.done) == 0
        s = env.step(s, jnp.zeros(4))
    assert float(s.done) == 1 and float(s.metrics["success"]) == 0
    near = TransportEnv(n_robots=4, start="long", success_distance=0.01, episode_steps=500)
    st = near.reset(jax.random.key(1))
    st = near.step(st, jnp.zeros(8))
    assert float(st.done) == 0
    ps = st.pipeline_state  # the object carried 2 cm away: the trial is a success
    st = st.replace(pipeline_state=ps.replace(env=ps.env.replace(world=ps.world.replace(ox=ps.world.ox + 0.02))))
    st = near.step(st, jnp.zeros(8))
    assert float(st.done) == 1 and float(st.metrics["success"]) == 1 and float(st.metrics["f2"]) >= 0.01
    with pytest.raises(ConfigError):
        TransportEnv(start="middle")


def _env_trial(env, genotype, bodies, k_noise, steps):
    """A CTRNN stepped through ``env`` from the scene ``bodies``: the final
    state and every step's observation."""
    s, (obs, _) = _ctrnn_run(env, genotype, env.reset_to(bodies, k_noise), steps)
    return s, obs

def test_env_and_rollout_share_one_step():
    """The brax environment runs the rollout's step (jaxtransport.env.step):
    the same trial agrees to float rounding for its first 20 steps (two
    compiled programs of one function round differently by an ulp, and
    contacts grow that into another trajectory later); a trial that reaches
    success is frozen from then on in both; the non-static Table 1 trial's
    hand moves the object in both, and without the hand it stays."""
    from jaxtransport.analysis.behaviour import COUNTER_FACTOR
    from jaxtransport.config import SimConfig, default_params
    from jaxtransport.io.sources import load_genotype

    g, _ = load_genotype("packaged:paper")
    k = jax.random.key(0)
    env = TransportEnv(n_robots=4, success_distance=0.05, episode_steps=400)
    bodies = scenarios.evolution_start(k, env.params, env.cfg)
    s, obs = jax.jit(lambda b, k: _env_trial(env, g, b, k, 400))(bodies, k)
    final, trace = run_trial(k, bodies, g, env.params, env.cfg, policies.CTRNN, 400, record=True)
    np.testing.assert_allclose(np.asarray(obs[:20]).reshape(20, 4, 15), trace.inputs[1:21], atol=1e-4)
    assert bool(final.done) and int(final.steps) < 400  # the rollout's trial reached success and stopped
    ps = s.pipeline_state
    assert bool(ps.env.done[0]) and int(ps.env.used[0]) < 400  # so did the environment's
    assert float(s.metrics["success"]) == 1 and float(s.metrics["f2"]) >= 0.05
    # frozen: one more step changes nothing of the trial, and earns nothing
    s2 = env.step(s, jnp.ones(8))
    assert np.array_equal(s2.pipeline_state.world.ox, ps.world.ox) and float(s2.reward) == 0.0
    # Table 1's non-static trial: one robot, the hand pushing the object back while the robot pushes
    p = default_params(success_distance=100.0)
    hand_force = COUNTER_FACTOR * float(p.push_force + p.mu_object * p.obj_mass * p.gravity)
    one = scenarios.single_start(p, SimConfig(n_robots=1))
    moved = {}
    for f in (0.0, hand_force):
        pf = p.replace(counter_force=jnp.float32(f))
        e = TransportEnv(n_robots=1, params=pf, counter_push=f > 0, episode_steps=462)
        s, _ = jax.jit(lambda b, k: _env_trial(e, g, b, k, 300))(one, k)
        final, _ = run_trial(k, one, g, pf, e.cfg, policies.CTRNN, 300)
        moved[f] = [float(np.linalg.norm(np.asarray(x) - np.asarray(one.obj_pos)))
                    for x in (s.pipeline_state.env.world.ox[0:1].tolist() + s.pipeline_state.env.world.oy[0:1].tolist(),
                              final.bodies.obj_pos)]
    assert max(moved[0.0]) < 0.005 and min(moved[hand_force]) > 0.02, moved


def test_brax_registry_and_training_wrappers():
    env = brax_envs.get_environment("jaxtransport", n_robots=2, episode_steps=5)
    assert env.observation_size == 30 and env.action_size == 4
    wrapped = brax_envs.training.wrap(env, episode_length=5)
    keys = jax.random.split(jax.random.PRNGKey(0), 6)
    s = jax.jit(wrapped.reset)(keys)
    step = jax.jit(wrapped.step)
    for _ in range(7):  # past the episode length: auto-reset
        s = step(s, jnp.ones((6, 4)))
    assert s.obs.shape == (6, 30) and np.all(np.isfinite(np.asarray(s.obs)))
    assert np.all(np.asarray(s.info["steps"]) == 2)


def test_shared_network_is_the_same_mlp_on_every_robot():
    nets = make_es_networks(45, 6)
    params = nets.policy_network.init(jax.random.PRNGKey(0))
    obs = jax.random.uniform(jax.random.PRNGKey(1), (2, 45))
    out = nets.policy_network.apply(None, params, obs)  # (2, 12): 6 means then 6 scales
    swapped = obs.reshape(2, 3, 15)[:, ::-1].reshape(2, 45)  # robots 0 and 2 exchanged
    out2 = nets.policy_network.apply(None, params, swapped)
    loc, loc2 = out[:, :6].reshape(2, 3, 2), out2[:, :6].reshape(2, 3, 2)
    np.testing.assert_allclose(loc[:, ::-1], loc2, atol=1e-6)
    assert make_ppo_networks(45, 6).value_network is not None


def test_brax_es_trainer_through_the_script(tmp_path, capsys):
    """scripts/train_brax.py runs brax's ES trainer with the shared network and
    writes its outputs; --json keeps the last line clean."""
    import json
    import os
    from tests._scripts import script_main

    main = script_main("train_brax")
    out = str(tmp_path / "es")
    args = ["--trainer", "es", "--robots", "2", "--episode-steps", "10", "--timesteps", "640", "--evals", "2",
            "--out", out, "--json"]
    assert main(args) == 0
    r = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    assert r["network"] == "shared per robot" and np.isfinite(r["final_eval_return"])
    for name in ("config.json", "progress.csv", "progress.png", "params.pkl"):
        assert os.path.getsize(os.path.join(out, name)) > 0
    assert main(args) == 2  # never overwrite a result
    assert "already holds" in capsys.readouterr().err


def test_brax_ppo_trainer_runs_on_the_env():
    from brax.training.agents.ppo import train as ppo_train

    env = TransportEnv(n_robots=2, episode_steps=20)
    evals = []
    _, params, _ = ppo_train.train(
        env, num_timesteps=2 * 8 * 20 * 2, episode_length=20, num_envs=8, batch_size=8, num_minibatches=2,
        unroll_length=5, num_updates_per_batch=1, num_evals=2, num_eval_envs=4, network_factory=make_ppo_networks,
        seed=0, progress_fn=lambda step, m: evals.append(float(m["eval/episode_reward"])))
    assert len(evals) == 2 and np.all(np.isfinite(evals))


def test_brax_gym_vector_gym_and_dm_env_wrappers_run_an_episode():
    """brax's own wrappers read ``env.dt`` and ``env.sys.actuator.ctrl_range``:
    each runs an episode of the task, with the native rewards."""
    pytest.importorskip("gym")
    pytest.importorskip("dm_env")
    from brax.envs.wrappers import dm_env as brax_dm
    from brax.envs.wrappers import gym as brax_gym

    one = brax_envs.create("jaxtransport", episode_length=6, auto_reset=True, n_robots=2, episode_steps=6)
    g = brax_gym.GymWrapper(one, seed=2)
    assert g.action_space.shape == (4,) and float(g.action_space.low[0]) == -1.0
    assert g.metadata["video.frames_per_second"] == pytest.approx(1 / 0.13)
    native = TransportEnv(n_robots=2, episode_steps=6)
    key = jax.random.split(jax.random.PRNGKey(2))[1]  # the key GymWrapper.reset passes on
    s = native.reset(key)
    obs = g.reset()
    np.testing.assert_allclose(np.asarray(obs), np.asarray(s.obs), atol=1e-6)
    for t in range(6):
        obs, reward, done, info = g.step(np.ones(4, np.float32))
        s = native.step(s, jnp.ones(4))
        assert float(reward) == pytest.approx(float(s.reward), abs=1e-6)
    assert float(done) == 1.0 and "f2" in info
    v = brax_gym.VectorGymWrapper(brax_envs.create("jaxtransport", episode_length=6, batch_size=3, n_robots=2,
                                                   episode_steps=6))
    obs = v.reset()
    obs, reward, done, info = v.step(np.zeros((3, 4), np.float32))
    assert obs.shape == (3, 30) and reward.shape == (3,) and v.action_space.shape == (3, 4)
    dm = brax_dm.DmEnvWrapper(one)
    ts = dm.reset()
    assert ts.first() and ts.observation.shape == (30,) and dm.action_spec().shape == (4,)
    for _ in range(6):
        ts = dm.step(np.zeros(4, np.float32))
    assert ts.last()
