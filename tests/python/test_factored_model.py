"""A factored POMDP defined in Python (fbrl.domains.FactoredModel): a copy of Factored Tiger
built from arrays is the built-in model (the same PomdpX file as `fbrl export`, the same returns
as the built-in domain for every learning agent), and bad pieces are refused by name."""

import numpy as np
import pytest

import fbrl
from fbrl import domains, experiments

LISTEN, OPEN_LEFT, OPEN_RIGHT = 2, 0, 1


def tiger_copy(builtin, reward=None):
    """Factored Tiger from the built-in's CPTs (as arrays) and a Python reward function (or
    the `reward` given)."""
    n = len(builtin.state_variables)
    transitions = {}
    for a, action in enumerate(builtin.action_names):
        net = builtin.true_model(a)
        transitions[action] = {
            v: ([net.variables[p] for p in net.parents(v)], np.array(net.cpt(v)))
            for v in net.variables[n:]}
    start = builtin.start_model()
    start_cpts = {v: ([start.variables[p] for p in start.parents(v)], np.array(start.cpt(v)))
                  for v in start.variables}

    given = reward

    def reward(s, a, s2):  # s[0]: the tiger (0 left, 1 right) before the action
        if a == LISTEN:
            return -1.0
        return -100.0 if s[0] == a else 10.0  # open-left (0) with the tiger left: the tiger

    return domains.FactoredModel(
        "factored-tiger", states=dict(builtin.state_variables),
        observations=dict(builtin.observation_variables), actions=builtin.action_names,
        transitions=transitions, start=start_cpts, reward=reward if given is None else given,
        terminal=lambda s, a, s2: a != LISTEN, discount=builtin.discount)


def test_python_factored_tiger_is_the_builtin(tmp_path, cli):
    builtin = domains.make("factored-tiger", tiger_features=1)
    model = tiger_copy(builtin)
    cli("export", "--domain", "factored-tiger", "--tiger-features", 1, "--out",
        tmp_path / "cli.pomdpx")
    assert model.pomdpx() == (tmp_path / "cli.pomdpx").read_text()
    env = model.make(tmp_path / "py.pomdpx", prior=domains.prior_dict(builtin))
    assert env.action_names == builtin.action_names and env.discount == builtin.discount
    small = dict(seed=7, horizon=8, particles=30, simulations=40, threads=1, quiet=True)
    for agent in ("fba-pomcp", "knows-structure", "ba-pomcp", "pomcp"):
        a = experiments.run("factored-tiger", agent, 2, 3, tmp_path / f"b-{agent}",
                            tiger_features=1, **small)
        extra = {} if agent == "pomcp" else {"prior": str(tmp_path / "py.pomdpx.prior.json")}
        b = experiments.run(tmp_path / "py.pomdpx", agent, 2, 3, tmp_path / f"p-{agent}",
                            **extra, **small)
        assert a["runs_finished"] == b["runs_finished"] == 2
        ra = experiments.load(tmp_path / f"b-{agent}").returns
        rb = experiments.load(tmp_path / f"p-{agent}").returns
        assert ra.tolist() == rb.tolist(), agent


def test_reward_tables_over_named_variables_equal_the_function():
    builtin = domains.make("factored-tiger", tiger_features=2)
    tiger, last = builtin.state_variables[0][0], builtin.state_variables[-1][0]
    by_function = tiger_copy(builtin)
    # The same reward as one table over (action, tiger): the file's bits are the function's.
    table = np.array([[-100.0, 10.0], [10.0, -100.0], [-1.0, -1.0]])  # [action, tiger]
    by_table = tiger_copy(builtin, reward=[(["action", tiger], table)])
    assert by_table.pomdpx() == by_function.pomdpx()
    # Terms are summed, over the state now, next and the action, in any axis order.
    bonus = np.array([[0.0, 0.5, 0.25], [2.0, 0.0, 0.125]])  # [last', action]
    summed = tiger_copy(builtin, reward=[(["action", tiger], table),
                                         ([last + "'", "action"], bonus), ([], 0.75)])
    plus = tiger_copy(builtin, reward=lambda s, a, s2: (
        -1.0 if a == LISTEN else (-100.0 if s[0] == a else 10.0)) + bonus[s2[-1], a] + 0.75)
    assert summed.pomdpx() == plus.pomdpx()
    assert summed.pomdpx() != by_function.pomdpx()
    bad = [([(["action", "action"], np.zeros((3, 3)))], "twice"),
           ([(["action", tiger], table.T)], r"shape \(2, 3\), expected \(3, 2\)"),
           ([([tiger], [np.nan, 0.0])], "not finite"), ([(tiger, [0.0, 1.0])], "expected")]
    for terms, message in bad + [([(["nope"], [1.0, 2.0])], "unknown variable 'nope'")]:
        with pytest.raises(fbrl.InvalidArgumentError, match=message):
            tiger_copy(builtin, reward=terms)


def test_bad_pieces_are_refused_by_name(tmp_path):
    builtin = domains.make("factored-tiger", tiger_features=1)
    model = tiger_copy(builtin)
    t = {a: dict(v) for a, v in zip(builtin.action_names,
                                    [model_transitions(builtin, a) for a in range(3)])}
    bad = dict(t)
    bad["listen"] = dict(t["listen"])
    bad["listen"]["hear"] = (["tiger'"], np.array([[0.5, 0.5]]))
    with pytest.raises(fbrl.InvalidArgumentError, match=r"cpts\['hear'\]: shape \(1, 2\)"):
        domains.FactoredModel("x", dict(builtin.state_variables),
                              dict(builtin.observation_variables), builtin.action_names, bad,
                              start={"tiger": ([], [0.5, 0.5]), "f1": ([], [0.5, 0.5])},
                              reward=0.0)
    missing = {a: v for a, v in t.items() if a != "listen"}
    with pytest.raises(fbrl.InvalidArgumentError, match="nothing for action 'listen'"):
        domains.FactoredModel("x", dict(builtin.state_variables),
                              dict(builtin.observation_variables), builtin.action_names,
                              missing, start={}, reward=0.0)
    rows = dict(t)
    rows["listen"] = dict(t["listen"])
    rows["listen"]["hear"] = (["tiger'"], np.array([[0.5, 0.4], [0.5, 0.5]]))
    m = domains.FactoredModel("x", dict(builtin.state_variables),
                              dict(builtin.observation_variables), builtin.action_names, rows,
                              start={"tiger": ([], [0.5, 0.5]), "f1": ([], [0.5, 0.5])},
                              reward=0.0)
    # The PomdpX reader's own check of the rows, with its message.
    with pytest.raises(fbrl.Error, match="sum"):
        m.make(tmp_path / "bad.pomdpx")
    with pytest.raises(fbrl.InvalidArgumentError, match="reward: expected an array of shape"):
        domains.FactoredModel("x", dict(builtin.state_variables),
                              dict(builtin.observation_variables), builtin.action_names, t,
                              start={"tiger": ([], [0.5, 0.5]), "f1": ([], [0.5, 0.5])},
                              reward=np.zeros((2, 2))).pomdpx()


def model_transitions(builtin, a):
    n = len(builtin.state_variables)
    net = builtin.true_model(a)
    return {v: ([net.variables[p] for p in net.parents(v)], np.array(net.cpt(v)))
            for v in net.variables[n:]}
