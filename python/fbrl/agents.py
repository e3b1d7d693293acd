"""The agents of ``fbrl run``, driven one call at a time from Python.

``make(name, domain, seed=..., **params)`` builds the agent ``name`` (``fba-pomcp``,
``no-reinvigoration``, ``knows-structure``, ``knows-structure-is``, ``ba-pomcp``, ``pomcp``, and
the test agent ``random``) for ``domain`` (an :class:`fbrl.domains.Domain`) with the belief,
reinvigoration and planner parameters of ``fbrl run`` (``particles=100``, ``simulations=1000``,
...). ``seed`` seeds the agent's engine, which every call then uses.

A loop that repeats the runner reproduces its returns bit for bit (see :func:`run_episode` and
:func:`fbrl.experiments.run_seeds`)::

    env_seed, agent_seed = fbrl.experiments.run_seeds(20190513, run)
    env = fbrl.domains.make("factored-tiger")
    agent = fbrl.agents.make("fba-pomcp", env, seed=agent_seed, particles=100)
    env.reset(seed=env_seed)
    returns = [fbrl.agents.run_episode(agent, env, reset=(e > 0)) for e in range(10)]
"""

import operator

from . import _params
from ._fbrl import InvalidArgumentError
from ._fbrl import agents as _core
from ._fbrl.agents import Agent, PythonModelAgent  # noqa: F401

__all__ = ["Agent", "PythonModelAgent", "make", "names", "rollout_policies", "run_episode"]


def make(name: str, domain, seed: int = 0, **params) -> Agent:
    """The agent ``name`` of ``fbrl run`` on ``domain``, its engine seeded with ``seed``.

    ``params`` are the belief, reinvigoration and planner parameters of ``fbrl run`` (snake_case
    flag names); the domain's own parameters come from ``domain``. Raises
    fbrl.InvalidArgumentError with the runner's message on a bad name or parameter.
    """
    try:
        seed = operator.index(seed)
    except TypeError:
        raise InvalidArgumentError(f"seed: expected an integer, got {type(seed).__name__}") \
            from None
    return _core.make(str(name), domain, seed, params)


_params.attach(make, ("belief", "reinvigoration", "planner"))


def names() -> "list[str]":
    """The built-in agent names."""
    return _core.names()


def rollout_policies() -> "list[str]":
    """The planner's rollout policies (the values of the ``rollout`` parameter)."""
    return _core.rollout_policies()


def run_episode(agent: Agent, env, reset: bool = True, seed=None) -> float:
    """Plays one episode as ``fbrl run`` does and returns its discounted return.

    ``reset``: reset ``env`` first (``seed`` passed on). The episode ends when the environment
    terminates or truncates (the horizon); the agent's episode is then ended.
    """
    if reset:
        env.reset(seed=seed)
    gamma = env.discount
    ret, weight = 0.0, 1.0
    while True:
        action = agent.act()
        obs, reward, terminated, truncated, _ = env.step(action)
        ret += weight * reward
        weight *= gamma
        agent.observe(action, obs, reward, terminated)
        if terminated or truncated:
            break
    agent.end_episode()
    return ret
