"""fbrl.domains: the registry's domains in the Gymnasium calling convention."""

import pathlib

import numpy as np
import pytest

import fbrl
import fbrl.domains as domains


def test_names_and_spaces():
    assert {"tiger", "factored-tiger", "collision-avoidance", "gridworld"} <= set(domains.names())
    env = domains.make("factored-tiger", tiger_features=2)
    assert env.action_space.n == env.num_actions == 3
    assert env.action_names == ["open-left", "open-right", "listen"]
    assert env.state_variables == [("tiger", ["left", "right"]), ("f1", ["0", "1"]),
                                   ("f2", ["0", "1"])]
    assert env.observation_variables == [("hear", ["hear-left", "hear-right"])]
    # The observations, then no_observation (what reset() returns: nothing heard yet).
    assert env.num_observations == 2 and env.observation_space.n == 3
    assert env.no_observation == 2
    assert env.params["tiger_features"] == 2
    assert env.horizon == 30 and env.discount == 0.95


def test_reset_step_convention():
    env = domains.make("factored-tiger", tiger_features=1, horizon=4)
    obs, info = env.reset(seed=3)
    assert obs == env.no_observation and env.observation_space.contains(obs)
    assert info["steps"] == 0
    listen = env.action_names.index("listen")
    for t in range(1, 5):
        obs, reward, terminated, truncated, info = env.step(listen)
        assert isinstance(obs, int) and env.observation_space.contains(obs)
        assert obs != env.no_observation
        assert isinstance(reward, float) and reward == -1.0
        assert terminated is False
        assert truncated is (t == 4)  # the horizon cuts the episode
        features = info["observation_features"]
        space = env.observation_variables
        # the features encode the flat index, feature 0 most significant
        idx = 0
        for (name, values), v in zip(space, features):
            idx = idx * len(values) + int(v)
        assert idx == obs
    with pytest.raises(ValueError, match=r"step\(\) after the episode ended"):
        env.step(listen)
    env.reset()
    env.step(listen)


def test_seeded_resets_repeat():
    def episode(env, seed):
        env.reset(seed=seed)
        listen = env.action_names.index("listen")
        return [env.step(listen)[0] for _ in range(10)]

    a = domains.make("factored-tiger", tiger_features=1, horizon=10)
    b = domains.make("factored-tiger", tiger_features=1, horizon=10)
    assert episode(a, 5) == episode(b, 5)
    # Without a seed the engine carries on (a new episode, not a replay of the last one).
    first = episode(a, 9)
    a.reset()
    again = [a.step(a.action_names.index("listen"))[0] for _ in range(10)]
    assert len(again) == 10 and episode(a, 9) == first


def test_true_model_is_read_only_numpy():
    env = domains.make("factored-tiger", tiger_features=1)
    for a in range(env.num_actions):
        net = env.true_model(a)
        assert net.num_inputs == 2 and net.num_outputs == 2 + 1
        for node in range(net.num_inputs, len(net.variables)):
            cpt = net.cpt(node)
            assert cpt.shape[:-1] == tuple(net.cardinalities[p] for p in net.parents(node))
            np.testing.assert_allclose(cpt.sum(axis=-1), 1.0, atol=1e-12)
            assert not cpt.flags.writeable
    # listening hears the tiger's side with the configured accuracy
    env = domains.make("tiger", tiger_listen_accuracy=0.75)
    listen = env.action_names.index("listen")
    net = env.true_model(listen)
    obs_node = len(net.variables) - 1
    cpt = net.cpt(obs_node)
    assert sorted(np.round(cpt.max(axis=-1), 12).tolist()) == [0.75, 0.75]


def test_bad_arguments_raise_with_the_cli_message(cli):
    with pytest.raises(ValueError, match="unknown parameter 'no_such'"):
        domains.make("tiger", no_such=1)
    with pytest.raises(fbrl.InvalidArgumentError) as err:
        domains.make("factored-tiger", tiger_listen_accuracy=1.5)
    p = cli("run", "--domain", "factored-tiger", "--agent", "random", "--runs", 1, "--episodes", 1,
            "--tiger-listen-accuracy", 1.5, "--out", "/nonexistent/x", check=False)
    # The command line's message, with the keyword in place of the flag.
    assert str(err.value) == "tiger_listen_accuracy: must be in [0, 1], got '1.5'"
    assert p.returncode == 2 and "--tiger-listen-accuracy: must be in [0, 1], got '1.5'" in p.stderr
    with pytest.raises(ValueError, match="unknown domain"):
        domains.make("nosuch")
    with pytest.raises(ValueError, match="does not apply to domain 'tiger'"):
        domains.make("tiger", ca_width=5)
    with pytest.raises(ValueError, match="is not a parameter of a domain"):
        domains.make("tiger", particles=10)
    with pytest.raises(FileNotFoundError):
        domains.read_pomdp("/nonexistent.pomdp")
    env = domains.make("tiger")
    with pytest.raises(ValueError, match=r"step\(\) before reset\(\)"):
        env.step(0)
    env.reset(seed=1)
    with pytest.raises(ValueError, match=r"action 7 outside \[0, 3\)"):
        env.step(7)
    with pytest.raises(TypeError):
        env.step("left")


def test_pomdp_file(tmp_path):
    path = tmp_path / "tiny.pomdp"
    path.write_text("""discount: 0.9
values: reward
states: a b
actions: stay flip
observations: see-a see-b
start: uniform
T: stay
identity
T: flip
0 1
1 0
O: * : a : see-a 0.8
O: * : a : see-b 0.2
O: * : b : see-a 0.3
O: * : b : see-b 0.7
R: flip : * : * : * -1
""")
    env = domains.read_pomdp(path, horizon=3)
    assert env.action_names == ["stay", "flip"] and env.state_names == ["a", "b"]
    assert env.observation_names == ["see-a", "see-b"]
    T = env.transition_matrix()
    np.testing.assert_array_equal(T[1], [[0, 1], [1, 0]])
    O = env.observation_matrix()
    np.testing.assert_allclose(O[0], [[0.8, 0.2], [0.3, 0.7]])
    assert env.discount == 0.9  # the file's, unless discount= is given
    assert domains.read_pomdp(path, discount=0.5).discount == 0.5
    env.reset(seed=2)
    assert env.step(1)[1] == -1.0


def test_convention_close_np_random_pickle():
    import pickle

    env = domains.make("factored-tiger", tiger_features=1, horizon=5)
    obs, _ = env.reset(seed=3)
    draws = env.np_random.integers(100, size=5).tolist()
    env.reset(seed=3)
    assert env.np_random.integers(100, size=5).tolist() == draws  # seeded by reset(seed)
    # A pickled domain is the same domain (its parameters), to be reset.
    copy = pickle.loads(pickle.dumps(env))
    assert copy.params == env.params and copy.name == env.name
    listen = env.action_names.index("listen")
    a = [env.reset(seed=9)[0]] + [env.step(listen)[0] for _ in range(4)]
    b = [copy.reset(seed=9)[0]] + [copy.step(listen)[0] for _ in range(4)]
    assert a == b
    env.close()
    assert env.closed
    with pytest.raises(fbrl.InvalidArgumentError, match="after close"):
        env.reset()
    with pytest.raises(fbrl.InvalidArgumentError, match="after close"):
        env.step(0)


def test_keywords_floats_paths_and_missing_files(tmp_path):
    with pytest.raises(fbrl.InvalidArgumentError, match="^tiger_features: expected an integer"):
        domains.make("factored-tiger", tiger_features=3.0)
    with pytest.raises(fbrl.InvalidArgumentError, match="^horizon: expected an integer"):
        domains.make("factored-tiger", horizon=np.float64(4))
    assert domains.make("factored-tiger", tiger_features=np.int64(3)).params["tiger_features"] == 3
    with pytest.raises(fbrl.InvalidArgumentError, match="^discount: must be in"):
        domains.make("factored-tiger", discount=2.0)
    for missing in ("nothing.pomdpx", "nothing.pomdp", tmp_path / "nothing.pomdpx"):
        with pytest.raises(FileNotFoundError, match="nothing"):
            domains.make(missing)
    with pytest.raises(FileNotFoundError, match="no-prior.json"):
        domains.make(pathlib.Path(__file__).parent.parent.parent / "domains" / "data" /
                     "tiger.95.pomdp", prior_pomdp=tmp_path / "no-prior.json")


def test_signature_and_help_come_from_the_table():
    import inspect
    import pydoc

    sig = inspect.signature(domains.make)
    assert sig.parameters["tiger_features"].default == 7
    assert sig.parameters["tiger_features"].kind is inspect.Parameter.KEYWORD_ONLY
    assert "particles" not in sig.parameters  # an agent's parameter
    text = pydoc.render_doc(domains.make, renderer=pydoc.plaintext)
    assert "tiger_listen_accuracy: float = 0.85  [0, 1]" in text
    agent_sig = inspect.signature(fbrl.agents.make)
    assert agent_sig.parameters["particles"].default == 1000
    assert "resampling: str = 'multinomial'  one of multinomial" in fbrl.agents.make.__doc__
    run_sig = inspect.signature(fbrl.experiments.run)
    for name in ("shard", "run_limit", "quiet", "threads", "resume", "seed", "particles"):
        assert name in run_sig.parameters
