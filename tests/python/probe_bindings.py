"""Calls every public callable of the fbrl package with out-of-range integers and mismatched
shapes, and prints one line per call (run by test_bindings_bounds.py in a subprocess, so that a
crash names the call instead of killing pytest).

The callables are found by introspection: every public name of fbrl.bn, fbrl.domains,
fbrl.agents, fbrl.experiments and of the compiled fbrl._fbrl submodules, and every public method,
property and constructor of their classes. Their parameters come from the compiled functions'
docstrings (pybind11 writes "name(a: int, b: Structure) -> bool") or inspect.signature. Each
parameter is classified by its name (CLASSES below); a parameter no class names makes the probe
fail, so a new binding cannot go untested.

Protocol (stdout): "START <i> <name>" before probe i, then "END <i> ok" or "END <i> FAIL <why>";
"DONE" at the end. argv[1]: the first probe to run (the driver restarts after a crash), argv[2]:
a scratch folder.
"""

import inspect
import math
import os
import pathlib
import re
import sys
import traceback

import numpy as np

import fbrl
import fbrl.agents
import fbrl.bn
import fbrl.domains
import fbrl.experiments

START = int(sys.argv[1]) if len(sys.argv) > 1 else 0
SCRATCH = pathlib.Path(sys.argv[2] if len(sys.argv) > 2 else ".")
HERE = pathlib.Path(__file__).resolve().parent
ASIA = str(HERE.parent / "bn" / "data" / "asia.bif")
TIGER_POMDP = str(HERE.parent.parent / "domains" / "data" / "tiger.95.pomdp")

bn = fbrl.bn

# ---- the objects a probe is called on / with ---------------------------------------------------

_counter = [0]


def fresh_folder():
    _counter[0] += 1
    return str(SCRATCH / f"out{_counter[0]}")


def small_env():
    env = fbrl.domains.make("factored-tiger", horizon=3)
    env.reset(seed=1)
    return env


def pomdp_env():
    env = fbrl.domains.make(TIGER_POMDP, horizon=3)
    env.reset(seed=1)
    return env


_folder = []


def experiment_folder():
    """A finished experiment folder (made once)."""
    if not _folder:
        out = str(SCRATCH / "experiment")
        fbrl.experiments.run("factored-tiger", "fba-pomcp", runs=1, episodes=1, out=out,
                             threads=1, progress=False, particles=4, simulations=8, horizon=3)
        _folder.append(out)
    return _folder[0]


def py_tiger_step(state, action, rng):
    if action == 2:
        return state, state if rng.uniform() < 0.85 else 1 - state, -1.0, False
    return state, 0, (-100.0 if action == state else 10.0), True


def py_tiger():
    return fbrl.agents.PythonModelAgent(py_tiger_step, lambda rng: int(rng.below(2)), 3,
                                        particles=5, simulations=10)


def machine_parts():
    keep, coin = np.eye(2), np.full((2, 2), 0.5)
    return dict(
        name="machine", states={"broken": ["no", "yes"], "dust": 2},
        observations={"alarm": ["off", "on"]}, actions=["check", "repair"],
        transitions={a: {"broken'": (["broken"], keep), "dust'": (["dust"], coin),
                         "alarm": (["broken'"], keep * 0.7 + 0.15)}
                     for a in ("check", "repair")},
        start={"broken": ([], [0.5, 0.5]), "dust": ([], [0.5, 0.5])}, reward=0.0,
        terminal=None, discount=0.95)


def machine():
    return fbrl.domains.FactoredModel(**machine_parts())


def small_agent(env=None):
    env = env if env is not None else small_env()
    return fbrl.agents.make("fba-pomcp", env, seed=1, particles=4, simulations=8)


def asia():
    return bn.read_bif(ASIA)


def results():
    z = np.zeros((1, 2))
    zi = np.zeros((1, 2), dtype=np.int64)
    return fbrl.experiments.Results(folder="x", config={}, runs=np.zeros(1, dtype=np.int64),
                                    returns=z, steps=zi, seconds_per_step=z,
                                    reinvigorations=zi, belief_failures=zi)


# The instance each class's methods are probed on, by class name.
INSTANCES = {
    "Rng": lambda: bn.Rng(1),
    "Edit": lambda: bn.Edit("add", 0, 2),
    "Structure": lambda: bn.Structure([2, 2], [2, 2]),
    "StructurePrior": lambda: bn.StructurePrior(2, 2),
    "Proposal": lambda: bn.propose_toggle(bn.Structure([2, 2], [2, 2]), bn.StructurePrior(2, 2),
                                          bn.Rng(1)),
    "Network": asia,
    "ScoreResult": lambda: bn.bd_score(asia().sample(20, seed=1), asia()),
    "LearnResult": lambda: bn.hill_climb(asia().sample(20, seed=1)),
    "McmcResult": lambda: bn.structure_mcmc(np.zeros((5, 2), dtype=int), iterations=5, burn_in=0),
    "Domain": small_env,
    "Agent": small_agent,
    "Results": results,
    "Discrete": lambda: fbrl.domains.Discrete(3),
    "FactoredModel": machine,
    "PythonModelAgent": py_tiger,
}

# ---- parameters: a valid value, and the bad values to try --------------------------------------

# Integers that index something: each bad value must be refused (fbrl.InvalidArgumentError; a
# TypeError or OverflowError is accepted for values beyond the C type of the parameter).
INDEX_BAD = [-5, -1, 10**6, 10**8, 2**31, 2**63]
# Counts and sizes: negative values refused; large ones are legal (and costly), not tried.
SIZE_BAD = [-5, -1, 2**63]
# Seeds: any unsigned 64-bit integer; others refused.
SEED_BAD = [-1, 2**64]


def mismatched_structures():
    return [bn.Structure([2, 2, 2], [2]), bn.Structure([], [2, 2, 2]), bn.Structure([2], [])]


def bad_parent_lists():
    return [[10**6], [-5], [3], [2, 3]]  # for node 3 of Structure([2, 2], [2, 2])


def mismatched_priors():
    return [bn.StructurePrior(3, 1), bn.StructurePrior(0, 4), bn.StructurePrior(0, 0)]


def bad_parents():
    return [[[0]], {0: [10**6]}, {"nope": []}, [[-5], [], [], [], [], [], [], []],
            bn.Structure([2, 2, 2], [2]), bn.Structure([], [3] * 8), bn.Structure([2], [2] * 7)]


def bad_data():
    return [np.zeros((4, 3), dtype=int), np.zeros(4, dtype=int), np.full((4, 8), 7),
            np.zeros((4, 8))]


# Parameter name -> (class, valid value factory, bad values factory). Classes:
#   index / size / seed   integers, see above (bad values must be refused)
#   shape                 an object with a shape: the bad values are objects of another shape;
#                         refused when the call has another shaped argument (or self) to match
#   free                  probed with the bad values, any outcome but a crash
#   plain                 only the valid value is used
def const(v):
    return lambda: v


def P(cls, valid, bad=None):
    return (cls, valid, bad if bad is not None else (lambda: []))


CLASSES = {
    # indices
    "parent": P("index", const(0)),
    "child": P("index", const(2)),
    "output": P("index", const(1)),
    "index": P("index", const(0)),
    "action": P("index", const(0)),
    "node": P("index", const(2)),
    "particle": P("index", const(0)),
    "observation": P("index", const(0)),
    # sizes and counts
    "n": P("size", const(3)),
    "k": P("size", const(1)),
    "num_inputs": P("size", const(2)),
    "num_outputs": P("size", const(2)),
    "iterations": P("size", const(5)),
    "burn_in": P("size", const(0)),
    "thin": P("size", const(1)),
    "runs": P("size", const(1)),
    "episodes": P("size", const(1)),
    "threads": P("size", const(1)),
    "run": P("size", const(0)),
    "max_parents": P("size", const(-1), const([-5, 2**63])),
    "window": P("size", const(1)),
    "restarts": P("size", const(0)),
    "perturbation": P("size", const(1)),
    "tabu_length": P("size", const(10)),
    "patience": P("size", const(10)),
    # seeds
    "seed": P("seed", const(1)),
    # execution options of experiments.run
    "shard": P("free", const(None), const(["0/2", "3/2", (0, 2), "x", 5])),
    "run_limit": P("size", const(0)),
    "quiet": P("plain", const(True)),
    "max_total_episodes": P("free", const(1e7), const([0, -1.0, float("nan")])),
    # shaped objects
    "structure": P("shape", lambda: bn.Structure([2, 2], [2, 2]), mismatched_structures),
    "prior": P("shape", lambda: bn.StructurePrior(2, 2), mismatched_priors),
    "parents": P("shape", lambda: asia(), bad_parents),
    "data": P("shape", lambda: asia().sample(10, seed=1), bad_data),
    "values": P("shape", const(np.zeros(8, dtype=int)),
                const([np.zeros(3, dtype=int), np.zeros((2, 8), dtype=int), np.full(8, 5),
                       np.zeros(8)])),
    "a": P("shape", lambda: bn.Structure([2, 2], [2, 2]), mismatched_structures),
    "b": P("shape", lambda: bn.Structure([2, 2], [2, 2]), mismatched_structures),
    "start": P("shape", const(None), bad_parents),
    "whitelist": P("free", const(None),
                   const([[("asia", "nope")], [(0, 10**6)], [(0, 0)], ["ab"], [(1.5, 2)]])),
    "blacklist": P("free", const(None),
                   const([[("asia", "nope")], [(0, 10**6)], [(0, 0)], ["ab"], [(1.5, 2)]])),
    "input_cardinalities": P("free", const([2]), const([[-1], [0], [2**31], [2.5]])),
    "output_cardinalities": P("free", const([2]), const([[-1], [0], [2**31], [2.5]])),
    "edit": P("free", lambda: bn.Edit("add", 0, 2),
              lambda: [bn.Edit("add", 10**6, 0), bn.Edit("remove", 0, 10**6),
                       bn.Edit("reverse", 10**6, 2), bn.Edit("add", 0, 1),
                       bn.Edit("add", 0, 2**31 - 1)]),
    # plain values
    "rng": P("plain", lambda: bn.Rng(1)),
    "network": P("plain", asia),
    "domain": P("plain", small_env),
    "env": P("plain", small_env),
    "agent": P("plain", small_agent),
    "p": P("free", const(0.3), const([float("nan"), -1.0, 2.0])),
    "edge_probability": P("free", const(0.5), const([float("nan"), -1.0])),
    "ess": P("free", const(1.0), const([float("nan"), -1.0, 0.0])),
    "reverse_probability": P("free", const(0.2), const([float("nan"), -1.0, 2.0])),
    "reward": P("plain", const(0.0)),
    "allow_intra_slice": P("plain", const(True)),
    "terminal": P("plain", const(False)),
    "reset": P("plain", const(True)),
    "resume": P("plain", const(False)),
    "progress": P("plain", const(False)),
    "band": P("plain", const(True)),
    "kind": P("plain", const("add")),
    "score": P("plain", const("bdeu")),
    "name": P("plain", const("asia")),
    "text": P("plain", lambda: asia().to_bif()),
    "path": P("plain", const(str(ASIA))),
    "folder": P("plain", fresh_folder),
    "out": P("plain", fresh_folder),
    "options": P("plain", const(None)),
    "x": P("free", const(1), const([-1, 10**30, "a"])),
    "other": P("plain", const(None)),
    "ax": P("plain", const(None)),
    "labels": P("plain", const(None)),
    "folders": P("plain", lambda: [results()]),
    "params": P("free", const({}),
                const([{"horizon": -5}, {"horizon": 2**63}, {"horizon": 2.5},
                       {"discount": 2.0}, {"particles": -5}, {"nope": 1}])),
}

# Valid values that depend on the callable (qualified name -> {parameter: factory}).
OVERRIDES = {
    "_fbrl.domains.make": {"name": const("factored-tiger")},
    "_fbrl.agents.make": {"name": const("fba-pomcp"), "params": const({"particles": 4,
                                                                     "simulations": 8})},
    "_fbrl.experiments.run": {"params": const({"particles": 4, "simulations": 8,
                                               "horizon": 3})},
    "_fbrl.experiments.load": {"folder": experiment_folder},
    "Agent.counts": {"node": const(8)},
    "Agent.expected_cpt": {"node": const(8)},
    "Network.index": {"name": const("asia")},
    "Network.parents": {"node": const(2)},
    "Network.cpt": {"node": const(2)},
    "Network.sample": {"n": const(3)},
    "Structure.has_edge": {"child": const(3)},
    "Structure.set_parents": {"node": const(3), "parents": const([0])},
    "Structure.creates_cycle": {"child": const(3)},
    "Structure.parents": {"node": const(3)},
    "StructurePrior.__init__": {},
    "StructurePrior.max_in_degree": {"child": const(3)},
    "bd_score": {"prior": const(None)},
    "structure_mcmc": {"prior": const(None)},
    "fit_cpts": {"prior": asia},
    "hill_climb": {"prior": asia},
    "tabu_search": {"prior": asia},
    "write_bif": {"path": lambda: fresh_folder() + ".bif"},
    "read_pomdp": {"path": const(str(TIGER_POMDP))},
    "Agent.observe": {"observation": const(0)},
    "domains.make": {"name": const("factored-tiger")},
    "agents.make": {"name": const("fba-pomcp"), "params": const({"particles": 4,
                                                               "simulations": 8})},
    "Network.__init__": {"parents": const({"b": ["a"]})},
    "FactoredModel.make": {"path": lambda: fresh_folder() + ".pomdpx"},
    "FactoredModel.write_pomdpx": {"path": lambda: fresh_folder() + ".pomdpx"},
    "experiments.run": {"domain": const("factored-tiger"), "agent": const("fba-pomcp"),
                        "runs": const(1), "episodes": const(1), "out": fresh_folder,
                        "params": const({"particles": 4, "simulations": 8, "horizon": 3})},
    "experiments.load": {"folder": experiment_folder},
    "Discrete.__init__": {},
}
# For these parameters of a callable the bad values of the class are not tried (they are a
# different thing there).
EXEMPT = {
    ("StructurePrior.__init__", "edge_probability"),
}
# Parameter names that mean something else on one callable: (callable, parameter) -> class.
RENAMED = {
    ("bd_score", "prior"): P("plain", const(None)),
    ("structure_mcmc", "prior"): P("plain", const(None)),
    ("order_mcmc", "prior"): P("plain", const(None)),
    ("fit_cpts", "prior"): P("plain", const(None)),
    ("hill_climb", "prior"): P("plain", const(None)),
    ("tabu_search", "prior"): P("plain", const(None)),
    ("make", "domain"): P("plain", small_env),
    ("run", "domain"): P("plain", const("factored-tiger")),
    ("run", "agent"): P("plain", const("fba-pomcp")),
    ("Discrete.__init__", "n"): P("size", const(3), const([-5, -1])),
    ("Network.__init__", "variables"): P("free", const([("a", 2), ("b", ["x", "y"])]),
                                         const([[("a", 0)], [("a", -1)], [("a", 2.5)], [("a",)],
                                                ["ab"], [("a", 2**31)]])),
    ("Network.__init__", "cpts"): P("shape", const({"a": [.5, .5], "b": [[.9, .1], [.2, .8]]}),
                                    const([{"a": [.5, .5]}, {"a": [.5, .5], "b": [.5, .5]},
                                           {"a": [-1, 2], "b": [[.9, .1], [.2, .8]]},
                                           {"a": [.5, .5], "b": [[.9, .1], [.2, .8]], "c": [1]},
                                           {"a": ["x", "y"], "b": [[.9, .1], [.2, .8]]}])),
    ("Network.__init__", "parents"): P("shape", const({"b": ["a"]}),
                                       const([{"b": ["zz"]}, {"a": ["b"], "b": ["a"]},
                                              {"b": [10**6]}, {"b": ["b"]}])),
    ("Network.__init__", "num_inputs"): P("index", const(0)),
    **{("FactoredModel.__init__", k): P("plain", lambda k=k: machine_parts()[k])
       for k in ("name", "states", "observations", "actions", "start")},
    ("FactoredModel.__init__", "transitions"): P("shape", lambda: machine_parts()["transitions"],
                                                 lambda: [{"check": {}}, {"check": {"alarm": ([], [1.0])}, "repair": {}},
                    {a: {"broken'": (["nope"], np.eye(2))} for a in ("check", "repair")},
                    {a: {"broken'": (["broken"], np.eye(3))} for a in ("check", "repair")}]),
    ("FactoredModel.__init__", "reward"): P("free", const(0.0),
                                            const([np.zeros((2, 2)), "x", float("nan")])),
    ("FactoredModel.__init__", "terminal"): P("free", const(None), const([np.zeros(3), "x"])),
    ("FactoredModel.make", "prior"): P("plain", const(None)),
    ("factored_pomdpx", "name"): P("plain", const("machine")),
    ("factored_pomdpx", "actions"): P("plain", lambda: machine().actions),
    ("factored_pomdpx", "models"): P("shape", lambda: machine()._models,
                                     lambda: [[], machine()._models[:1], [asia(), asia()]]),
    ("factored_pomdpx", "start"): P("shape", lambda: machine()._start,
                                    lambda: [asia(), small_env().true_model(0)]),
    ("factored_pomdpx", "reward"): P("shape", lambda: machine()._reward,
                                     const([np.zeros((2, 2)), np.zeros((4, 2, 3))])),
    ("factored_pomdpx", "terminal"): P("shape", lambda: machine()._terminal,
                                       const([np.zeros((2, 2)), np.zeros((4, 2, 3))])),
    ("PythonModelAgent.__init__", "step"): P("free", const(py_tiger_step),
                                              const([None, 3, lambda s, a, r: None])),
    ("PythonModelAgent.__init__", "start"): P("free", const(lambda rng: 0), const([None, 3])),
    ("PythonModelAgent.__init__", "likelihood"): P("free", const(None), const([3])),
    ("PythonModelAgent.__init__", "num_actions"): P("size", const(3), const([0, -1, 2**40])),
    # A Python model's observations are any integers (it declares no observation count).
    ("PythonModelAgent.observe", "observation"): P("free", const(0), const([-5, 10**6])),
    ("PythonModelAgent.__init__", "max_depth"): P("size", const(10), const([0, -1, 2**40])),
    ("Rng.below", "n"): P("free", const(3), const([0, -1, 2**64])),
    ("Structure.set_parents", "parents"): P("shape", const([0]), bad_parent_lists),
    ("Results.__init__", "folder"): P("plain", const("x")),
    ("Results.__init__", "config"): P("plain", const({})),
    ("Results.__init__", "params"): P("plain", const({})),
    ("Results.__init__", "problems"): P("plain", const([])),
    ("Results.__init__", "reinvigoration_records"): P("plain", const({})),
    ("Results.__init__", "reinvigoration_edges"): P("plain", const({})),
    **{("Results.__init__", f): P("plain", lambda f=f: getattr(results(), f))
       for f in ("runs", "returns", "steps", "seconds_per_step", "reinvigorations",
                 "belief_failures")},
    ("plot", "output"): P("plain", const(None)),
    ("Discrete.sample", "rng"): P("plain", const(None)),
    ("Edit.__init__", "parent"): P("free", const(0), const([-5, 2**31])),
    ("Edit.__init__", "child"): P("free", const(1), const([-5, 2**31])),
}
# Callables not called (they would block or need a display), with the reason.
SKIP = {
    "plot": "draws with matplotlib (a Python function over load(); nothing compiled)",
    "reinvigoration_frame": "a pandas DataFrame of two dicts (pandas may be absent)",
}

# The instance of a class some methods need instead of INSTANCES' (Class.name -> factory).
INSTANCE_FOR = {
    "Domain.transition_matrix": pomdp_env,
    "Domain.observation_matrix": pomdp_env,
    "Domain.state_names": pomdp_env,
    "Domain.observation_names": pomdp_env,
}

SHAPED_SELF = {"Structure", "StructurePrior", "Network", "Agent", "Domain"}

# ---- finding the callables ---------------------------------------------------------------------

SIG_RE = re.compile(r"^(?:\d+\. )?(\w+)\((.*)\) -> ")


def split_params(text):
    """'a: int, b: List[int] = [1, 2]' -> ['a', 'b'] (ignores commas inside brackets)."""
    out, depth, cur = [], 0, ""
    for ch in text:
        if ch in "([{<":
            depth += 1
        elif ch in ")]}>":
            depth -= 1
        if ch == "," and depth == 0:
            out.append(cur)
            cur = ""
        else:
            cur += ch
    if cur.strip():
        out.append(cur)
    names = []
    for item in out:
        item = item.strip()
        if item in ("*", "/") or item.startswith("*"):
            continue
        names.append((item.split(":")[0].split("=")[0].strip(), "=" in item))
    return names


def signatures(obj, name):
    """The parameter lists of `obj` (one per overload), without self: [[(name, has_default)]]."""
    try:
        sig = inspect.signature(obj)
        params = []
        for p in sig.parameters.values():
            if p.name == "self" or p.kind in (p.VAR_POSITIONAL,):
                continue
            if p.kind == p.VAR_KEYWORD:
                continue
            params.append((p.name, p.default is not p.empty))
        return [params]
    except (TypeError, ValueError):
        pass
    doc = getattr(obj, "__doc__", "") or ""
    out = []
    for line in doc.splitlines():
        m = SIG_RE.match(line.strip())
        if m and m.group(1) == name:
            params = [(n, d) for n, d in split_params(m.group(2)) if n != "self"]
            out.append(params)
    if not out:
        raise RuntimeError(f"{name}: no signature found")
    return out


def public_names(module):
    """The module's listing: its __all__ and every other public name defined in fbrl."""
    names = set(getattr(module, "__all__", []))
    for n in dir(module):
        if n.startswith("_"):
            continue
        o = getattr(module, n)
        if callable(o) and (getattr(o, "__module__", None) or "").startswith("fbrl"):
            names.add(n)
    return sorted(names)


def callables():
    """[(qualified name, short name, class name or None, object)] of every public callable,
    each object once (a Python module re-exporting a compiled one names it once)."""
    modules = [("bn", fbrl.bn), ("domains", fbrl.domains), ("agents", fbrl.agents),
               ("experiments", fbrl.experiments), ("_fbrl.bn", fbrl._fbrl.bn),
               ("_fbrl.domains", fbrl._fbrl.domains), ("_fbrl.agents", fbrl._fbrl.agents),
               ("_fbrl.experiments", fbrl._fbrl.experiments)]
    seen = set()
    out = []
    for mod_name, module in modules:
        for name in public_names(module):
            obj = getattr(module, name)
            if id(obj) in seen:
                continue
            seen.add(id(obj))
            if inspect.isclass(obj):
                if issubclass(obj, BaseException):
                    continue
                cname = obj.__name__
                if cname not in INSTANCES:
                    out.append((cname, "__init__", cname, None))  # reported: no instance
                    continue
                if not type(vars(obj).get("__init__")).__name__ == "wrapper_descriptor":
                    out.append((f"{cname}.__init__", "__init__", cname, obj))
                else:  # a compiled class without a constructor: must say so (TypeError)
                    out.append((f"{cname}.__init__", "noctor", cname, obj))
                for attr, member in sorted(vars(obj).items()):
                    if attr.startswith("_"):
                        continue
                    out.append((f"{cname}.{attr}", attr, cname, member))
            elif callable(obj):
                out.append((f"{mod_name}.{name}", name, None, obj))
    return out


# ---- the probes --------------------------------------------------------------------------------


def lookup(table, qual, short, cname):
    """The entry of `table` for a callable: by qualified name, then Class.name, then name."""
    for key in (qual, f"{cname}.{short}" if cname else None, short):
        if key is not None and key in table:
            return table[key]
    return None


TABLE = {r["name"]: r for r in fbrl._fbrl.experiments.param_table()}


def table_bad(row):
    """Values outside a row of the runner's table: below its minimum, above its maximum, a float
    for an integer, an unknown choice."""
    out = []
    if row["type"] in ("int", "float"):
        if row["min"] > -1e299:
            out.append(row["min"] - 1 if row["type"] == "float" or not row["min_open"]
                       else row["min"])
        if row["max"] < 1e299:
            out.append(row["max"] + 1)
        if row["type"] == "int":
            out += [2.5, 2**63]
        else:
            out.append(float("nan"))
    if row["choices"]:
        out.append("no-such-choice")
    return [int(v) if row["type"] == "int" and isinstance(v, float) and v.is_integer() else v
            for v in out]


def classify(qual, short, cname, param):
    for key in (qual, f"{cname}.{short}" if cname else None, short):
        if key is not None and (key, param) in RENAMED:
            return RENAMED[(key, param)]
    if param in CLASSES:
        return CLASSES[param]
    if param in TABLE:  # a parameter of `fbrl run`: refused outside the table's range
        row = TABLE[param]
        return P("table", const(row["default"]), lambda row=row: table_bad(row))
    return None


def expect_refused(exc, value):
    """Is `exc` an acceptable refusal of `value`? fbrl.InvalidArgumentError always; a TypeError
    or OverflowError (the binding layer's refusal) for an integer beyond the parameter's C type:
    negative for an unsigned one, 2**31 and beyond for an int."""
    if isinstance(exc, fbrl.InvalidArgumentError):
        return True
    beyond = isinstance(value, int) and not (0 <= value < 2**31)
    # A float for an integer parameter: pybind11 refuses it by type.
    return (beyond or isinstance(value, float)) and isinstance(exc, (TypeError, OverflowError))


def make_probes():
    """[(tag, kind, qual, short, cname, obj, params, bad, must_refuse)]."""
    probes = []
    for qual, short, cname, obj in callables():
        if lookup(SKIP, qual, short, cname) is not None:
            continue
        if obj is None:
            probes.append((qual, "noinstance", qual, short, cname, None, None, None, False))
            continue
        if short == "noctor":
            probes.append((qual, "noctor", qual, short, cname, obj, None, None, False))
            continue
        if isinstance(obj, property):
            probes.append((qual, "get", qual, short, cname, obj, None, None, False))
            continue
        if not callable(obj):
            continue  # a plain class attribute
        fn = obj.__init__ if short == "__init__" else obj
        sigs = signatures(fn, short)
        for overload, params in enumerate(sigs):
            tag = f"{qual}#{overload + 1}" if len(sigs) > 1 else qual
            unknown = [n for n, _ in params if classify(qual, short, cname, n) is None]
            if unknown:
                probes.append((tag, "unclassified", qual, short, cname, obj, unknown, None, False))
                continue
            probes.append((tag, "baseline", qual, short, cname, obj, params, None, False))
            shaped = [n for n, _ in params if classify(qual, short, cname, n)[0] == "shape"]
            for pname, _ in params:
                cls, _, bad = classify(qual, short, cname, pname)
                values = bad() or {"index": INDEX_BAD, "size": SIZE_BAD,
                                   "seed": SEED_BAD}.get(cls, [])
                if cls == "shape":
                    must = len(shaped) > 1 or cname in SHAPED_SELF
                else:
                    must = cls in ("index", "size", "seed", "table")
                for v in values:
                    probes.append((tag, "bad", qual, short, cname, obj, params, (pname, v), must))
    return probes


def call(qual, short, cname, obj, params, bad):
    over = lookup(OVERRIDES, qual, short, cname) or {}
    kwargs = {}
    for pname, has_default in params:
        # Parameters with a default keep it unless a valid value is listed for this callable.
        if has_default and pname not in over:
            continue
        valid = classify(qual, short, cname, pname)[1]
        kwargs[pname] = over.get(pname, valid)()
    if bad is not None:
        kwargs[bad[0]] = bad[1]
    if cname is None:
        fn = obj
    elif short == "__init__":
        fn = obj
    else:
        fn = getattr(instance(cname, short), short)
    return fn(**kwargs)


def instance(cname, short):
    return INSTANCE_FOR.get(f"{cname}.{short}", INSTANCES[cname])()


def main():
    probes = make_probes()
    for i, (tag, kind, qual, short, cname, obj, params, bad, must) in enumerate(probes):
        if i < START:
            continue
        what = tag if bad is None else f"{tag}({bad[0]}={bad[1]!r:.60})"
        print(f"START {i} {kind} {what}", flush=True)
        verdict = "ok"
        try:
            if kind == "unclassified":
                verdict = f"FAIL no class for parameter(s) {params}: add them to CLASSES"
            elif kind == "noinstance":
                verdict = f"FAIL class {cname} has no entry in INSTANCES"
            elif kind == "noctor":
                try:
                    obj()
                    verdict = "FAIL constructed without arguments"
                except TypeError:
                    pass
            elif kind == "get":
                try:
                    getattr(instance(cname, short), short)
                except fbrl.Error:
                    pass  # a refusal (e.g. no search yet) is fine; a crash is not
            else:
                try:
                    call(qual, short, cname, obj, params, bad)
                    if kind == "bad" and must:
                        verdict = "FAIL accepted"
                except Exception as e:  # noqa: BLE001
                    msg = str(e).splitlines()[0] if str(e) else ""
                    if kind == "baseline":
                        verdict = f"FAIL the valid call raised {type(e).__name__}: {msg}"
                    elif must and not expect_refused(e, bad[1]):
                        verdict = f"FAIL raised {type(e).__name__}: {msg}"
                    elif not isinstance(e, (fbrl.Error, TypeError, OverflowError, ValueError)):
                        verdict = f"FAIL raised {type(e).__name__}: {msg}"
        except Exception:  # noqa: BLE001 -- a bug of this script
            verdict = "FAIL probe error " + traceback.format_exc().replace("\n", " | ")
        print(f"END {i} {verdict}", flush=True)
    print(f"DONE {len(probes)}", flush=True)


if __name__ == "__main__":
    main()
