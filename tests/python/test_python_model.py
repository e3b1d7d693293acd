"""fbrl.agents.PythonModelAgent: POMCP and the particle belief over a model written in Python."""

import numpy as np
import pytest

import fbrl
from fbrl import agents

LEFT, RIGHT, LISTEN = 0, 1, 2  # actions: open left, open right, listen; states: tiger left/right


def tiger_step(state, action, rng):
    """Classic Tiger (listen accuracy 0.85): (next_state, observation, reward, done)."""
    if action == LISTEN:
        heard = state if rng.uniform() < 0.85 else 1 - state
        return state, heard, -1.0, False
    return state, 0, (-100.0 if action == state else 10.0), True


def tiger_start(rng):
    return int(rng.below(2))


def tiger_likelihood(next_state, action, observation):
    if action != LISTEN:
        return 0.5
    return 0.85 if observation == next_state else 0.15


def make(seed, **kw):
    return agents.PythonModelAgent(tiger_step, tiger_start, 3, discount=0.95, particles=50,
                                   simulations=300, exploration=110.0, max_depth=10, seed=seed,
                                   **kw)


def test_pomcp_on_a_python_tiger_listens_first_and_is_reproducible():
    for seed in (1, 2, 3):
        agent = make(seed, likelihood=tiger_likelihood)
        assert agent.act() == LISTEN  # opening now is worth -45, listening more
        r = agent.root_statistics
        assert r["simulations"] == 300 == r["root_visits"] == sum(r["visits"])
        assert r["value"] == r["values"][LISTEN] == max(r["values"])
    # Same seed, same choices (every draw from the agent's engine).
    runs = []
    for _ in range(2):
        agent = make(7)
        actions = []
        for obs in (0, 0, 1):
            a = agent.act()
            actions.append(a)
            agent.observe(a, obs if a == LISTEN else 0, -1.0, a != LISTEN)
            if a != LISTEN:
                agent.end_episode()
        runs.append(actions)
    assert runs[0] == runs[1]


def test_impossible_observations_restart_the_belief_and_errors_propagate():
    agent = make(1, likelihood=lambda s, a, o: 0.0)
    agent.observe(LISTEN, 0, -1.0, False)
    assert agent.belief_failures == 1
    bad = agents.PythonModelAgent(lambda s, a, rng: (s, 0), tiger_start, 3, simulations=5)
    with pytest.raises(fbrl.InvalidArgumentError, match=r"step: must return \(next_state"):
        bad.act()

    def broken(s, a, rng):
        raise RuntimeError("my model is broken")

    with pytest.raises(RuntimeError, match="my model is broken"):
        agents.PythonModelAgent(broken, tiger_start, 3, simulations=5).act()
    with pytest.raises(fbrl.InvalidArgumentError, match="particles must be in"):
        agents.PythonModelAgent(tiger_step, tiger_start, 3, particles=0)
    with pytest.raises(fbrl.InvalidArgumentError, match="action 5 outside"):
        make(1).observe(5, 0, 0.0, False)
