"""Your own factored POMDP from arrays (fbrl.domains.FactoredModel)."""

import itertools
import json
import os

import numpy as np

from . import bn
from ._fbrl import InvalidArgumentError
from ._fbrl import domains as _core

# Refuse tabulating reward and terminal beyond this many (s, a, s') triples.
MAX_TRIPLES = 50_000_000


def _variables(what, given):
    if not isinstance(given, dict) or not given:
        raise InvalidArgumentError(f"{what}: expected a non-empty dict {{name: states}}")
    out = []
    for name, states in given.items():
        if not (isinstance(states, int) and not isinstance(states, bool)):
            states = [str(s) for s in states]
            # Values named 0, 1, ... are unnamed values (what a cardinality gives).
            if states == [str(k) for k in range(len(states))]:
                states = len(states)
        out.append((str(name), states))
    return out


class FactoredModel:
    """A factored POMDP defined in Python and built into the C++ model of the built-in domains.

    ``states`` and ``observations``: ``{name: cardinality or [state names]}`` (ordered);
    ``actions``: the action names. ``transitions[action][node] = (parents, cpt)`` for every
    next-state node (``name'``) and observation node of every action: ``parents`` are names
    (state variables ``x`` at t, next-state ``x'``), ``cpt`` an array of shape (parent
    cardinalities in the network's node order..., cardinality), rows summing to 1.
    ``start[name] = (parents, cpt)`` over the state variables. ``reward(s, a, s')`` and
    ``terminal(s, a, s')`` (``s``, ``s'`` as tuples of state values, ``a`` the action index) are
    evaluated once per triple when the model is built (refused beyond ``MAX_TRIPLES``); arrays
    of shape (states, actions, states) over the flat state indices are taken as they are.
    ``reward`` may also be a list of terms ``(variables, table)``, summed: ``variables`` names
    state variables now (``x``) or next (``x'``) and ``"action"``, ``table`` is an array over
    their values in that order (the action axis has one entry per action).

    ``write_pomdpx(path)`` exports it; ``make(path, prior=None, **params)`` writes it to
    ``path`` (and ``prior``, the content of a JSON prior file as a dict, next to it as
    ``<path>.prior.json``) and returns the domain, read back by the PomdpX reader: validation
    has the file reader's messages, and agents run it at C++ speed.
    """

    def __init__(self, name, states, observations, actions, transitions, start, reward,
                 terminal=None, discount=0.95):
        self.name = str(name)
        self.states = _variables("states", states)
        self.observations = _variables("observations", observations)
        self.actions = [str(a) for a in actions]
        self.discount = float(discount)
        if not 0.0 < self.discount <= 1.0:
            raise InvalidArgumentError(f"discount must be in (0, 1], got {discount!r}")
        n = len(self.states)
        nodes = (self.states + [(v + "'", s) for v, s in self.states] + self.observations)
        self._models = []
        for a in self.actions:
            if a not in transitions:
                raise InvalidArgumentError(f"transitions: nothing for action '{a}'")
            table = transitions[a]
            cpts, parents = {}, {}
            for node, spec in table.items():
                if not (isinstance(spec, tuple) and len(spec) == 2):
                    raise InvalidArgumentError(
                        f"transitions['{a}']['{node}']: expected (parents, cpt)")
                parents[node], cpts[node] = list(spec[0]), spec[1]
            self._models.append(bn.Network(nodes, cpts=cpts, parents=parents, num_inputs=n,
                                           name=f"{self.name} / {a}"))
        start_cpts = {k: v[1] for k, v in start.items()}
        start_parents = {k: list(v[0]) for k, v in start.items()}
        self._start = bn.Network(self.states, cpts=start_cpts, parents=start_parents,
                                 name=f"{self.name} / start")
        self._reward = (self._reward_terms(reward) if isinstance(reward, list)
                        else self._tabulate("reward", reward, float))
        self._terminal = self._tabulate("terminal", terminal if terminal is not None else False,
                                        bool)

    def _tabulate(self, what, f, kind):
        sizes = [s if isinstance(s, int) else len(s) for _, s in self.states]
        num_states = int(np.prod(sizes))
        shape = (num_states, len(self.actions), num_states)
        if not callable(f):
            a = np.asarray(f, dtype=kind)
            return np.broadcast_to(a, shape).copy() if a.ndim == 0 else a
        triples = num_states * num_states * len(self.actions)
        if triples > MAX_TRIPLES:
            raise InvalidArgumentError(
                f"{what}: {triples} (s, a, s') triples to evaluate (at most {MAX_TRIPLES}); "
                "give an array instead")
        out = np.empty(shape, dtype=kind)
        flat = list(itertools.product(*[range(k) for k in sizes]))
        for i, s in enumerate(flat):
            for a in range(len(self.actions)):
                for j, t in enumerate(flat):
                    out[i, a, j] = f(s, a, t)
        return out

    def _reward_terms(self, terms):
        """The sum of reward tables over named variables, as the (s, a, s') table."""
        sizes = [s if isinstance(s, int) else len(s) for _, s in self.states]
        n, num_actions = len(sizes), len(self.actions)
        num_states = int(np.prod(sizes))
        if num_states * num_states * num_actions > MAX_TRIPLES:
            raise InvalidArgumentError(
                f"reward: {num_states * num_states * num_actions} (s, a, s') triples "
                f"(at most {MAX_TRIPLES})")
        # Axes of the table being summed: s_0..s_{n-1}, the action, s'_0..s'_{n-1}.
        dims = sizes + [num_actions] + sizes
        axis = {v: i for i, (v, _) in enumerate(self.states)}
        axis.update({v + "'": n + 1 + i for i, (v, _) in enumerate(self.states)})
        if "action" in axis:
            raise InvalidArgumentError("reward: a state variable named 'action' makes the "
                                       "terms ambiguous; give a function or an array")
        axis["action"] = n
        out = np.zeros(dims)
        for k, term in enumerate(terms):
            where = f"reward term {k}"
            if not (isinstance(term, tuple) and len(term) == 2) or isinstance(term[0], str):
                raise InvalidArgumentError(f"{where}: expected ([variables], table)")
            names = [str(v) for v in term[0]]
            for v in names:
                if v not in axis:
                    raise InvalidArgumentError(
                        f"{where}: unknown variable '{v}' (a state variable x, x' or 'action')")
            if len(set(names)) != len(names):
                raise InvalidArgumentError(f"{where}: a variable twice in {names}")
            table = np.asarray(term[1], dtype=float)
            shape = tuple(dims[axis[v]] for v in names)
            if table.shape != shape:
                raise InvalidArgumentError(
                    f"{where} over {names}: table of shape {table.shape}, expected {shape}")
            if not np.all(np.isfinite(table)):
                raise InvalidArgumentError(f"{where} over {names}: a value that is not finite")
            axes = [axis[v] for v in names]
            order = np.argsort(axes)
            view = [1] * len(dims)
            for ax in axes:
                view[ax] = dims[ax]
            out += np.transpose(table, order).reshape(view)
        return out.reshape(num_states, num_actions, num_states)

    def pomdpx(self) -> str:
        """The model as PomdpX text."""
        return _core.factored_pomdpx(self.name, self.actions, self._models, self._start,
                                     self._reward, self._terminal, self.discount, 30)

    def write_pomdpx(self, path) -> None:
        """Writes the model as a PomdpX file at ``path`` (str or pathlib.Path)."""
        text = self.pomdpx()
        path = os.fspath(path)
        tmp = f"{path}.partial"
        with open(tmp, "w") as f:
            f.write(text)
        os.replace(tmp, path)

    def make(self, path, prior=None, **params):
        """Writes the model to ``path`` (a ``.pomdpx`` file), the prior dict (if any) to
        ``<path>.prior.json``, and returns ``fbrl.domains.make(path, prior=..., **params)``."""
        from .domains import make

        path = os.fspath(path)
        if not path.endswith(".pomdpx"):
            raise InvalidArgumentError(f"path: '{path}' must end in .pomdpx")
        self.write_pomdpx(path)
        if prior is not None:
            prior_path = path + ".prior.json"
            with open(prior_path + ".partial", "w") as f:
                json.dump(prior, f, indent=1)
            os.replace(prior_path + ".partial", prior_path)
            params["prior"] = prior_path
        return make(path, **params)
