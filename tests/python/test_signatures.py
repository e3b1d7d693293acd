"""inspect.signature on the compiled classes' methods: every method of the package's classes
has a signature, except the overloaded ones (listed here); the methods stay the compiled
functions (no Python wrapper in between, so no cost per call)."""

import inspect

import pytest

from fbrl import _fbrl
import fbrl.agents as agents
import fbrl.bn as bn
import fbrl.domains as domains

# Overloaded methods: pybind11 lists each overload in the docstring; there is no one signature.
WITHOUT_SIGNATURE = {"StructurePrior.set_max_in_degree"}


def compiled_methods():
    for sub in (_fbrl.bn, _fbrl.domains, _fbrl.agents, _fbrl.experiments):
        for cls_name, cls in vars(sub).items():
            if not isinstance(cls, type) or issubclass(cls, BaseException):
                continue
            for name, member in vars(cls).items():
                if type(member).__name__ == "instancemethod":
                    yield f"{cls_name}.{name}", getattr(cls, name)


def test_every_compiled_method_has_a_signature():
    missing, seen = set(), 0
    for qualname, method in compiled_methods():
        seen += 1
        try:
            inspect.signature(method)
        except ValueError:
            missing.add(qualname)
    assert seen > 50  # the classes were walked
    assert missing == WITHOUT_SIGNATURE


def test_signatures_name_the_parameters_and_defaults():
    env = domains.make("factored-tiger", tiger_features=1, horizon=5)
    assert str(inspect.signature(env.reset)) == "(*, seed=None, options=None)"
    assert list(inspect.signature(env.step).parameters) == ["action"]
    agent = agents.make("fba-pomcp", env, seed=1, particles=5, simulations=5)
    assert str(inspect.signature(agent.act)) == "()"
    assert list(inspect.signature(agent.observe).parameters) == [
        "action", "observation", "reward", "terminal"]
    assert list(inspect.signature(agent.counts).parameters) == ["particle", "action", "node"]
    assert list(inspect.signature(bn.Structure.parents).parameters) == ["self", "node"]
    assert list(inspect.signature(bn.Structure).parameters) == [
        "input_cardinalities", "output_cardinalities"]  # constructors too
    # help() still shows pybind11's typed line.
    assert "reset(self: fbrl._fbrl.domains.Domain" in type(env).reset.__doc__


@pytest.mark.parametrize("cls,name", [(domains.Domain, "step"), (agents.Agent, "act"),
                                      (agents.Agent, "observe")])
def test_per_call_methods_stay_compiled(cls, name):
    member = vars(cls)[name]
    assert type(member).__name__ == "instancemethod"
    assert inspect.isbuiltin(member.__func__)


def test_module_functions_are_the_compiled_ones_with_signatures():
    # The extension's own signature lines make Python wrappers unnecessary: fbrl.bn's functions
    # and run_seeds are the compiled functions themselves.
    import fbrl.experiments as experiments
    for name in ("bd_score", "hill_climb", "order_mcmc", "structure_mcmc", "read_bif"):
        assert getattr(bn, name) is getattr(_fbrl.bn, name)
    assert experiments.run_seeds is _fbrl.experiments.run_seeds
    assert list(inspect.signature(bn.bd_score).parameters) == [
        "data", "parents", "score", "ess", "prior"]
    assert inspect.signature(experiments.run_seeds).parameters["run"].default is inspect._empty
