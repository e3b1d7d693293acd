#!/usr/bin/env python3
"""A small learning experiment on Factored Tiger, from Python.

Runs FBA-POMCP (the structure is learned) and "knows structure" on Factored Tiger with two
uninformative features through the same runner as `fbrl run`, plots both learning curves with
their 95% confidence bands, then plays one more agent step by step and prints the posterior
probability of every possible parent of the observation node after listening.

    PYTHONPATH=build/release/python python3 examples/python/learn_factored_tiger.py [OUT_DIR]

Takes about ten seconds on two cores (OUT_DIR defaults to ./factored-tiger-example); raise
--runs, --episodes and --simulations for a clearer picture (--help lists the options).
"""

import argparse
import os
import sys

import fbrl
from fbrl import agents, domains, experiments

DOMAIN = dict(tiger_features=2)
AGENT = dict(particles=100, simulations=200)
RUNS, EPISODES = 6, 30


def main(out_dir: str) -> None:
    os.makedirs(out_dir, exist_ok=True)
    folders = []
    for agent in ("fba-pomcp", "knows-structure"):
        folder = os.path.join(out_dir, agent)
        summary = experiments.run("factored-tiger", agent, RUNS, EPISODES, folder,
                                  resume=os.path.exists(os.path.join(folder, "config.json")),
                                  seed=1, **DOMAIN, **AGENT)
        print(summary["closing_line"])
        folders.append(folder)
    png = os.path.join(out_dir, "learning-curve.png")
    experiments.plot(folders, labels=["FBA-POMCP", "knows structure"], window=5, output=png)
    print(f"learning curves: {png}")

    # One agent played from Python: after some episodes, what does it believe about the
    # parents of the observation node when it listens?
    env = domains.make("factored-tiger", **DOMAIN)
    env_seed, agent_seed = experiments.run_seeds(1, 0)
    agent = agents.make("fba-pomcp", env, seed=agent_seed, **AGENT)
    returns = [agents.run_episode(agent, env, seed=env_seed if e == 0 else None)
               for e in range(EPISODES)]
    print(f"run 0 from Python: mean return {sum(returns) / len(returns):.2f} "
          f"(the runner's run 0: {experiments.load(folders[0]).returns[0].mean():.2f})")
    listen = env.action_names.index("listen")
    model = env.true_model(listen)
    n = len(env.state_variables)
    obs_node = 2 * n  # nodes: s (0..n-1), s' (n..2n-1), o (2n..)
    edges = agent.edge_probabilities(listen)
    print(f"P(parent -> {model.variables[obs_node]} | history), action '{env.action_names[listen]}':")
    for parent in range(n, 2 * n):
        true = "  (true parent)" if parent in model.parents(obs_node) else ""
        print(f"  {model.variables[parent]:>12}  {edges[parent, obs_node]:.3f}{true}")


if __name__ == "__main__":
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("out_dir", nargs="?", default="factored-tiger-example",
                    help="folder of the experiments and the plot (default: %(default)s)")
    ap.add_argument("--runs", type=int, default=RUNS, help="runs per agent (%(default)s)")
    ap.add_argument("--episodes", type=int, default=EPISODES, help="episodes per run (%(default)s)")
    ap.add_argument("--particles", type=int, default=AGENT["particles"], help="(%(default)s)")
    ap.add_argument("--simulations", type=int, default=AGENT["simulations"],
                    help="POMCP simulations per step (%(default)s)")
    args = ap.parse_args()
    RUNS, EPISODES = args.runs, args.episodes
    AGENT.update(particles=args.particles, simulations=args.simulations)
    try:
        main(args.out_dir)
    except fbrl.Error as e:
        sys.exit(f"error: {e}")
