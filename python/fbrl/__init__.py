"""fbrl: Bayesian reinforcement learning in factored POMDPs, from Python.

Submodules:
    fbrl.bn           Bayes nets: BIF files, sampling, BD scores, structure MCMC, 2-slice edits.
    fbrl.domains      the domains of ``fbrl run`` as environments (Gymnasium calling convention).
    fbrl.agents       the agents of ``fbrl run``, driven one call at a time, and their beliefs.
    fbrl.experiments  the experiment runner, its result folders, and plots.

Every computation happens in the C++ library (the compiled ``fbrl._fbrl``). fbrl's errors are
raised as :class:`fbrl.Error` subclasses that also derive from the matching builtin exception
(``ValueError``, ``FileNotFoundError``, ``ArithmeticError``), with fbrl's own messages.
"""

from . import _fbrl
from ._fbrl import (  # noqa: F401
    Error,
    FileNotFoundError,
    InvalidArgumentError,
    NumericalError,
    ParseError,
)

__version__ = _fbrl.__version__

from . import agents, bn, domains, experiments  # noqa: E402,F401

__all__ = [
    "Error",
    "FileNotFoundError",
    "InvalidArgumentError",
    "NumericalError",
    "ParseError",
    "agents",
    "bn",
    "domains",
    "experiments",
]
