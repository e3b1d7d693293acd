"""The domains of ``fbrl run`` as environments in the Gymnasium calling convention.

``make(name, **params)`` takes the registry names of ``fbrl run --domain`` (``tiger``,
``factored-tiger``, ``collision-avoidance``, ``gridworld``, or a ``.pomdp`` path) and the same
parameter names as its flags, in snake_case (``tiger_features=2``, ``horizon=20``). Only the
domain parameters, ``horizon`` and ``discount`` go here; the belief, reinvigoration and planner
parameters go to :func:`fbrl.agents.make`.

The returned :class:`Domain` follows Gymnasium's calling convention without needing Gymnasium::

    env = fbrl.domains.make("factored-tiger", tiger_features=2)
    obs, info = env.reset(seed=1)              # obs == env.no_observation: nothing heard yet
    obs, reward, terminated, truncated, info = env.step(env.action_space.sample())

An observation is the flat index of the observation features (feature 0 most significant): the
value agents observe. ``info["observation_features"]`` holds the features of a factored domain.
"""

from ._fbrl import domains as _core
from ._fbrl.domains import Domain  # noqa: F401
from . import _params
from ._factored import FactoredModel
from .spaces import Discrete

__all__ = ["Discrete", "Domain", "FactoredModel", "make", "names", "prior_dict", "read_pomdp"]


def _action_space(self) -> Discrete:
    """The actions 0 .. num_actions-1."""
    return Discrete(self.num_actions)


def _observation_space(self) -> Discrete:
    """The flat observation indices 0 .. num_observations-1, and num_observations: the
    ``no_observation`` that reset() returns (nothing heard yet)."""
    return Discrete(self.num_observations + 1)


Domain.action_space = property(_action_space)
Domain.observation_space = property(_observation_space)


def make(name: str, **params) -> Domain:
    """The domain ``name`` of ``fbrl run`` with parameters ``params`` (flag names, snake_case).

    Raises fbrl.InvalidArgumentError (a ValueError) with the runner's message for an unknown
    name, an unknown parameter or a value out of range, and fbrl.FileNotFoundError for a
    ``.pomdp`` or ``.pomdpx`` path (or a prior file) that does not exist. ``name`` may be a
    ``pathlib.Path``.
    """
    import os

    return _core.make(os.fspath(name), params)


def read_pomdp(path, **params) -> Domain:
    """A Cassandra ``.pomdp`` file as a domain (``discount`` overrides the file's)."""
    import os

    return _core.make(os.fspath(path), params)


_params.attach(make, ("experiment", "domain"), exclude=("runs", "episodes", "seed"))
_params.attach(read_pomdp, ("experiment", "domain"), exclude=("runs", "episodes", "seed"))


def prior_dict(domain: Domain) -> dict:
    """The prior of a factored domain as the content of a JSON prior file (``fbrl export
    --prior-out``): what :meth:`FactoredModel.make` takes as ``prior``."""
    return _core.prior_dict(domain)


def names() -> "list[str]":
    """The built-in domain names."""
    return _core.names()
