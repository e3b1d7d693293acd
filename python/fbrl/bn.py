"""Bayes nets: networks with named variables and states, BIF files, sampling, BD scores,
structure MCMC, and the 2-slice structure with its edits and Metropolis-Hastings proposals.

Everything here is fbrl's C++ (``fbrl bn score|sample|mcmc`` compute the same numbers)::

    net = fbrl.bn.read_bif("asia.bif")
    data = net.sample(1000, seed=1)            # int array, 1000 x variables
    total, families = fbrl.bn.bd_score(data, net, prior=net)
    post = fbrl.bn.structure_mcmc(data, iterations=5000, seed=2, prior=net)
    post.edge_probability                      # [parent, child]
"""

from ._fbrl.bn import (  # noqa: F401
    Edit,
    LearnResult,
    McmcResult,
    Network,
    Proposal,
    Rng,
    ScoreResult,
    Structure,
    StructurePrior,
    bd_score,
    compare,
    fit_cpts,
    hill_climb,
    order_mcmc,
    parse_bif,
    propose_reverse,
    propose_toggle,
    read_bif,
    structure_mcmc,
    tabu_search,
    toggle_proposal,
    write_bif,
)

from . import _signature

# inspect.signature and help() show each function's parameters and defaults.
for _name in ("bd_score", "compare", "fit_cpts", "hill_climb", "order_mcmc", "parse_bif",
              "propose_reverse", "propose_toggle", "read_bif", "structure_mcmc", "tabu_search",
              "toggle_proposal", "write_bif"):
    globals()[_name] = _signature.wrap(globals()[_name])
del _name

__all__ = [
    "Edit",
    "LearnResult",
    "McmcResult",
    "Network",
    "Proposal",
    "Rng",
    "ScoreResult",
    "Structure",
    "StructurePrior",
    "bd_score",
    "compare",
    "fit_cpts",
    "hill_climb",
    "order_mcmc",
    "parse_bif",
    "propose_reverse",
    "propose_toggle",
    "read_bif",
    "structure_mcmc",
    "tabu_search",
    "toggle_proposal",
    "write_bif",
]
