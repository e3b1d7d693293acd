"""fbrl.agents: a Python loop reproduces `fbrl run` bit for bit; the belief is readable."""

import numpy as np
import pytest

import fbrl
import fbrl.agents as agents
import fbrl.domains as domains
import fbrl.experiments as experiments

# A small experiment of each learning agent: seconds, not minutes.
DOMAIN = {"tiger_features": 1, "horizon": 10}
AGENT = {"particles": 40, "simulations": 40}
SEED = 424242


def python_loop(agent_name, runs, episodes, domain="factored-tiger", seed=SEED,
                domain_params=DOMAIN, agent_params=AGENT):
    returns = np.zeros((runs, episodes))
    for r in range(runs):
        env_seed, agent_seed = experiments.run_seeds(seed, r)
        env = domains.make(domain, **domain_params)
        agent = agents.make(agent_name, env, seed=agent_seed, **agent_params)
        for e in range(episodes):
            returns[r, e] = agents.run_episode(agent, env, seed=env_seed if e == 0 else None)
    return returns


@pytest.mark.parametrize("agent_name", ["fba-pomcp", "knows-structure", "ba-pomcp", "pomcp"])
def test_python_loop_equals_fbrl_run(agent_name, cli, tmp_path):
    runs, episodes = 2, 4
    out = tmp_path / agent_name
    cli("run", "--domain", "factored-tiger", "--agent", agent_name, "--runs", runs, "--episodes",
        episodes, "--seed", SEED, "--tiger-features", 1, "--horizon", 10, "--particles", 40,
        "--simulations", 40, "--threads", 2, "--quiet", "--out", out)
    expected = experiments.load(out).returns
    got = python_loop(agent_name, runs, episodes)
    assert got.tolist() == expected.tolist()  # bit for bit, not approximately


def test_fba_pomcp_with_reinvigoration_equals_fbrl_run(cli, tmp_path):
    # A threshold that fires often, so reinvigoration (MCMC in parallel chains) is exercised.
    params = dict(AGENT, threshold=-2.0, mcmc_chains=2, mcmc_burn_in=3)
    out = tmp_path / "reinvigorate"
    cli("run", "--domain", "factored-tiger", "--agent", "fba-pomcp", "--runs", 1, "--episodes", 5,
        "--seed", 7, "--tiger-features", 1, "--horizon", 10, "--particles", 40,
        "--simulations", 40, "--threshold", -2, "--mcmc-chains", 2, "--mcmc-burn-in", 3,
        "--quiet", "--out", out)
    res = experiments.load(out)
    assert res.reinvigorations.sum() > 0
    got = python_loop("fba-pomcp", 1, 5, seed=7, agent_params=params)
    assert got.tolist() == res.returns.tolist()


def test_belief_access():
    env = domains.make("factored-tiger", **DOMAIN)
    agent = agents.make("fba-pomcp", env, seed=3, **AGENT)
    assert agent.has_model_belief and agent.num_particles == 40
    w = agent.weights()
    assert w.shape == (40,) and abs(w.sum() - 1.0) < 1e-12
    agents.run_episode(agent, env, seed=1)
    listen = env.action_names.index("listen")
    edges = agent.edge_probabilities(listen)
    n = len(env.state_variables)
    m = len(env.observation_variables)
    assert edges.shape == (2 * n + m, 2 * n + m)
    assert np.all((edges >= 0) & (edges <= 1 + 1e-12))
    # the weighted fraction of particles with each edge, computed here from their graphs
    w = agent.weights()
    manual = np.zeros(2 * n + m)
    for i in range(agent.num_particles):  # Structure.parents takes the same node id
        for p in agent.particle_graphs(i)[listen].parents(2 * n):
            manual[p] += w[i]
    np.testing.assert_allclose(edges[:, 2 * n], manual, rtol=0, atol=1e-12)
    parents, cpt = agent.expected_cpt(0, listen, 2 * n)
    assert cpt.shape[:-1] == tuple(2 for _ in parents)
    np.testing.assert_allclose(cpt.sum(axis=-1), 1.0, atol=1e-12)
    parents2, counts = agent.counts(0, listen, 2 * n)
    assert parents2 == parents and np.all(counts >= 0)
    np.testing.assert_allclose(cpt, counts / counts.sum(axis=-1, keepdims=True))
    with pytest.raises(ValueError, match="particle 40 outside"):
        agent.particle_graphs(40)
    pomcp = agents.make("pomcp", env, seed=1, **AGENT)
    with pytest.raises(ValueError, match="has no factored model belief"):
        pomcp.weights()


def test_reading_the_belief_first_changes_nothing():
    def returns(peek):
        env = domains.make("factored-tiger", **DOMAIN)
        agent = agents.make("fba-pomcp", env, seed=11, **AGENT)
        if peek:
            agent.weights()
        return [agents.run_episode(agent, env, seed=2 if e == 0 else None) for e in range(3)]

    assert returns(True) == returns(False)


def test_bad_agent_arguments():
    env = domains.make("factored-tiger", **DOMAIN)
    with pytest.raises(ValueError, match="unknown agent 'nosuch'"):
        agents.make("nosuch", env)
    with pytest.raises(ValueError, match="is not a parameter of an agent"):
        agents.make("fba-pomcp", env, tiger_features=3)
    with pytest.raises(ValueError, match="^particles: must be in"):
        agents.make("fba-pomcp", env, particles=0)
    agent = agents.make("pomcp", env, seed=1, **AGENT)
    with pytest.raises(ValueError, match="action 5 outside"):
        agent.observe(5, 0, 0.0, False)
    with pytest.raises(ValueError, match="observation 99 outside"):
        agent.observe(0, 99, 0.0, False)
    with pytest.raises(TypeError):
        agents.make("pomcp", "factored-tiger")


@pytest.mark.parametrize("name", ["pomcp", "fba-pomcp", "ba-pomcp", "knows-structure"])
def test_root_statistics_after_act(name):
    env = domains.make("factored-tiger", tiger_features=1, horizon=5)
    env.reset(seed=2)
    agent = agents.make(name, env, seed=3, particles=20, simulations=64)
    with pytest.raises(fbrl.InvalidArgumentError, match="no search yet"):
        agent.root_statistics
    action = agent.act()
    r = agent.root_statistics
    # Every simulation visits the root once and one of its actions once (no tree reuse).
    assert r["simulations"] == 64 == r["root_visits"] == int(r["visits"].sum())
    assert r["action"] == action and r["value"] == r["values"][action]
    visited = r["visits"] > 0
    assert r["values"][action] == r["values"][visited].max()  # the best visited action
    assert np.all(r["values"][~visited] == 0.0)
    assert agents.rollout_policies() == ["uniform", "preferred", "value"]
    with pytest.raises(fbrl.InvalidArgumentError, match="does not plan"):
        agents.make("random", env, seed=1).root_statistics


@pytest.mark.parametrize("name", ["pomcp", "fba-pomcp"])
def test_preferred_rollout_option(name):
    env = domains.make("rocksample", horizon=5)
    env.reset(seed=2)
    agent = agents.make(name, env, seed=3, particles=20, simulations=64, rollout="preferred",
                        planning_cpu_seconds=100.0)
    action = agent.act()
    assert 0 <= action < env.num_actions
    assert agent.root_statistics["simulations"] == 64
    tiger = domains.make("tiger")
    with pytest.raises(fbrl.InvalidArgumentError, match="rollout 'preferred'.*'tiger'"):
        agents.make(name, tiger, seed=3, rollout="preferred")


def test_nodes_by_name_in_the_belief_methods():
    env = domains.make("factored-tiger", tiger_features=1, horizon=5)
    agent = agents.make("fba-pomcp", env, seed=3, particles=10, simulations=16)
    listen = env.action_names.index("listen")
    names = agent.node_names
    assert names == env.true_model(listen).variables == ["tiger", "f1", "tiger'", "f1'", "hear"]
    by_name = agent.counts(0, listen, "hear")
    by_id = agent.counts(0, listen, names.index("hear"))
    assert by_name[0] == by_id[0] and np.array_equal(by_name[1], by_id[1])
    assert agent.expected_cpt(0, listen, "hear")[1].shape[-1] == 2
    with pytest.raises(fbrl.InvalidArgumentError, match="unknown variable 'nope'"):
        agent.counts(0, listen, "nope")


# SysAdmin with 12 machines: the flat state sampler's kernel has 4^12 (1 + 12/2) > 2^22 nonzeros,
# so it is refused; the blocked and pgas samplers reach it from Python through the parameter
# table, and the Python loop gives `fbrl run`'s returns with the same flags.
SYSADMIN = {"sa_machines": 12, "horizon": 4}
SYSADMIN_AGENT = dict(particles=20, simulations=20, threshold=-0.01, trigger="log-likelihood",
                      mcmc_chains=1, mcmc_burn_in=2, mcmc_draws=20)


def sysadmin_flags(sampler, **extra):
    flags = ["--sa-machines", 12, "--horizon", 4, "--particles", 20, "--simulations", 20,
             "--threshold", -0.01, "--trigger", "log-likelihood", "--mcmc-chains", 1,
             "--mcmc-burn-in", 2, "--mcmc-draws", 20, "--mcmc-state-sampler", sampler]
    for k, v in extra.items():
        flags += ["--" + k.replace("_", "-"), v]
    return flags


@pytest.mark.parametrize("sampler,extra", [("blocked", {}), ("pgas", {"mcmc_pgas_particles": 3})])
def test_state_samplers_beyond_flat_equal_fbrl_run(sampler, extra, cli, tmp_path):
    out = tmp_path / sampler
    cli("run", "--domain", "sysadmin", "--agent", "fba-pomcp", "--runs", 1, "--episodes", 2,
        "--seed", 11, *sysadmin_flags(sampler, **extra), "--threads", 1, "--quiet", "--out", out)
    res = experiments.load(out)
    assert res.reinvigorations.sum() > 0     # the sampler ran, not only the particle filter
    params = dict(SYSADMIN_AGENT, mcmc_state_sampler=sampler, **extra)
    got = python_loop("fba-pomcp", 1, 2, domain="sysadmin", seed=11, domain_params=SYSADMIN,
                      agent_params=params)
    assert got.tolist() == res.returns.tolist()


def test_flat_sampler_refused_beyond_its_limit():
    env = domains.make("sysadmin", **SYSADMIN)
    with pytest.raises(fbrl.Error, match="flat"):
        agents.make("fba-pomcp", env, seed=1, mcmc_state_sampler="flat", **SYSADMIN_AGENT)
    with pytest.raises(fbrl.InvalidArgumentError, match="mcmc_state_sampler"):
        agents.make("fba-pomcp", env, seed=1, mcmc_state_sampler="gibbs")


def test_sysadmin_with_50_machines():
    env = domains.make("sysadmin", sa_machines=50, horizon=3)
    assert len(env.state_variables) == 50
    env.reset(seed=2)
    agent = agents.make("fba-pomcp", env, seed=2, particles=10, simulations=10,
                        mcmc_state_sampler="auto", trigger="log-likelihood-per-feature")
    action = agent.act()
    assert 0 <= action < env.action_space.n
    obs, reward, terminated, truncated, info = env.step(action)
    assert len(info["observation_features"]) == len(env.observation_variables)
    agent.observe(action, obs, reward, terminated)
