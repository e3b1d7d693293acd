#!/usr/bin/env python3
"""Your own factored POMDP from Python: a machine to repair, learned with FBA-POMCP.

A machine is broken or not (half the time at the start); a `dust` feature changes at random and
means nothing. Checking costs 1 and makes an alarm ring, more often when the machine is broken
(0.85 against 0.15); repairing ends the episode, +10 on a broken machine and -20 on a sound one.
The agent knows everything except the alarm: which features it depends on (broken', dust' or
both) and how. The model is written as a PomdpX file (readable by other PomdpX tools) with its
prior next to it, and an FBA-POMCP run on it reports the posterior of the alarm's parents.

    PYTHONPATH=build/release/python python3 examples/python/own_factored_pomdp.py [OUT_DIR]
"""

import argparse
import os
import sys

import numpy as np

import fbrl
from fbrl import agents, domains, experiments

CHECK, REPAIR = 0, 1


def machine() -> domains.FactoredModel:
    keep = np.eye(2)  # P(x' | x): the machine stays as it is
    coin = np.full((2, 2), 0.5)  # dust' regardless of dust
    # P(alarm = off, on | broken'): rows broken' = no, yes
    alarm = np.array([[0.85, 0.15], [0.15, 0.85]])
    transitions = {
        "check": {"broken'": (["broken"], keep), "dust'": (["dust"], coin),
                  "alarm": (["broken'"], alarm)},
        "repair": {"broken'": (["broken"], keep), "dust'": (["dust"], coin),
                   "alarm": ([], [0.5, 0.5])},
    }

    def reward(s, a, s2):
        if a == CHECK:
            return -1.0
        return 10.0 if s[0] == 1 else -20.0

    return domains.FactoredModel(
        "machine", states={"broken": ["no", "yes"], "dust": 2},
        observations={"alarm": ["off", "on"]}, actions=["check", "repair"],
        transitions=transitions, start={"broken": ([], [0.5, 0.5]), "dust": ([], [0.5, 0.5])},
        reward=reward, terminal=lambda s, a, s2: a == REPAIR, discount=0.95)


# The agent learns the alarm under `check`: parents among broken' and dust', prior mean
# uninformative about which one matters.
PRIOR = {"nodes": [{"action": "check", "node": "alarm", "required": [],
                    "candidates": ["broken'", "dust'"], "edge_probability": 0.5, "total": 4.0,
                    "mean": {"parents": [], "rows": [[0.5, 0.5]]}}]}


def main(args) -> None:
    os.makedirs(args.out_dir, exist_ok=True)
    model = machine()
    path = os.path.join(args.out_dir, "machine.pomdpx")
    env = model.make(path, prior=PRIOR, horizon=10)
    print(f"model: {path} (prior: {path}.prior.json)")
    small = dict(particles=args.particles, simulations=args.simulations, horizon=10)
    summary = experiments.run(path, "fba-pomcp", args.runs, args.episodes,
                              os.path.join(args.out_dir, "fba-pomcp"), seed=1, quiet=True,
                              prior=path + ".prior.json", **small)
    print(summary["closing_line"])
    # One run played from Python: the posterior over the alarm's parents under `check`.
    agent = agents.make("fba-pomcp", env, seed=2, particles=args.particles,
                        simulations=args.simulations)
    returns = [agents.run_episode(agent, env, seed=3 if e == 0 else None)
               for e in range(args.episodes)]
    print(f"from Python: mean return {np.mean(returns):.2f} over {len(returns)} episodes")
    edges = agent.edge_probabilities(CHECK)
    model_net = env.true_model(CHECK)
    alarm = model_net.index("alarm")
    for parent in ("broken'", "dust'"):
        true = " (true parent)" if model_net.index(parent) in model_net.parents(alarm) else ""
        print(f"  P({parent} -> alarm | history) = {edges[model_net.index(parent), alarm]:.2f}"
              f"{true}")


if __name__ == "__main__":
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("out_dir", nargs="?", default="machine-example",
                    help="folder of the model, its prior and the experiment (%(default)s)")
    ap.add_argument("--runs", type=int, default=4, help="(%(default)s)")
    ap.add_argument("--episodes", type=int, default=30, help="(%(default)s)")
    ap.add_argument("--particles", type=int, default=100, help="(%(default)s)")
    ap.add_argument("--simulations", type=int, default=200, help="(%(default)s)")
    try:
        main(ap.parse_args())
    except fbrl.Error as e:
        sys.exit(f"error: {e}")
