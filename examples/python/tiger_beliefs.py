#!/usr/bin/env python3
"""What a learning agent believes about Factored Tiger's listening, and when it opens a door.

Plays an agent on Factored Tiger from Python, step by step, and reads its particles:
  - at the end of every block of episodes: the weighted share of particles whose `hear` (under
    listen) has the tiger among its parents, the mean number of parents of `hear`, how many
    distinct parent sets of `hear` the particles hold, the expected listening accuracy of the
    tiger-edge particles (the mean over the rows of their expected hear CPT of
    P(hear = the tiger's side)), and the block's mean return;
  - at every door it opens: the belief that the door is safe (the weighted share of particles
    whose tiger is behind the other door) and whether it was.
The opening table groups the last 20% of the episodes by believed safety: a calibrated belief
is right as often as it says.

    PYTHONPATH=build/release/python python3 examples/python/tiger_beliefs.py \
        --agent fba-pomcp --episodes 500 --seeds 21,22,23,24 [--param mcmc_variant=original]

Each seed is one run with 100 particles at the paper's settings (rewards not used as evidence).
Needs numpy.
"""
import argparse

import numpy as np

from fbrl import agents, domains

LISTEN = 2  # Factored Tiger's actions: open-left, open-right, listen


def listening_summary(agent, n):
    """(tiger-edge share, mean number of parents of hear, distinct parent sets of hear,
    accuracy of the tiger-edge particles)."""
    hear, tiger = 2 * n, n  # node ids: inputs 0..n-1, next state n..2n-1, then hear
    w = agent.weights()
    share = parents = accuracy = 0.0
    parent_sets = set()
    for i in range(agent.num_particles):
        ps, cpt = agent.expected_cpt(i, LISTEN, hear)
        parents += w[i] * len(ps)
        parent_sets.add(tuple(sorted(ps)))
        if tiger in ps:
            rows = np.moveaxis(np.asarray(cpt), ps.index(tiger), 0)  # (tiger, others..., hear)
            share += w[i]
            accuracy += w[i] * 0.5 * (rows[0, ..., 0].mean() + rows[1, ..., 1].mean())
    return share, parents, len(parent_sets), (accuracy / share if share > 0 else float("nan"))


def play(agent_name, episodes, seed, params, blocks=5):
    domain, env = domains.make("factored-tiger"), domains.make("factored-tiger")
    n = len(domain.state_variables)
    agent = agents.make(agent_name, domain, seed=seed, **params)
    openings, summaries, returns = [], [], []
    block = max(1, episodes // blocks)
    for e in range(episodes):
        env.reset(seed=seed * 100003 + e)
        listens, total = 0, 0.0
        while True:
            action = agent.act()
            if action != LISTEN:
                w = agent.weights()
                tigers = np.array([agent.particle_state(i)[0] for i in range(agent.num_particles)])
                safe = float(np.sum(w * (tigers != action)))  # open-left is safe if tiger right
            observation, reward, terminal, truncated, _ = env.step(action)
            agent.observe(action, observation, reward, terminal)
            total += reward
            if action != LISTEN:
                openings.append((e, safe, reward > 0, listens))
            else:
                listens += 1
            if terminal or truncated:
                break
        agent.end_episode()
        returns.append(total)
        if (e + 1) % block == 0:
            summaries.append((e + 1, *listening_summary(agent, n), np.mean(returns[-block:])))
    return summaries, np.array(openings, dtype=float).reshape(-1, 4), np.array(returns)


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    # The agents whose model belief (particles with graphs and counts) the summary reads.
    ap.add_argument("--agent", default="fba-pomcp",
                    choices=["fba-pomcp", "no-reinvigoration", "knows-structure"],
                    help="an agent with a model belief (default: %(default)s)")
    ap.add_argument("--episodes", type=int, default=500, help="(default: %(default)s)")
    ap.add_argument("--seeds", default="21,22,23,24", help="(default: %(default)s)")
    ap.add_argument("--particles", type=int, default=100, help="(default: %(default)s)")
    ap.add_argument("--param", action="append", default=[],
                    help="another agent parameter KEY=VALUE (e.g. simulations=200)")
    args = ap.parse_args()
    params = {"particles": args.particles}
    for kv in args.param:
        key, value = kv.split("=", 1)
        params[key] = int(value) if value.lstrip("-").isdigit() else value
    openings, returns = [], []
    print("| seed | episodes | tiger-edge share | parents of hear | parent sets | "
          "accuracy, tiger edge | block's return |")
    print("|---:|---:|---:|---:|---:|---:|---:|")
    for seed in (int(s) for s in args.seeds.split(",")):
        summaries, o, r = play(args.agent, args.episodes, seed, params)
        for e, share, parents, sets, accuracy, block_return in summaries:
            print(f"| {seed} | {e} | {share:.2f} | {parents:.2f} | {sets} | {accuracy:.3f} | "
                  f"{block_return:.1f} |")
        openings.append(o)
        returns.append(r)
    o = np.concatenate(openings)
    last = o[o[:, 0] >= 0.8 * args.episodes]
    tail = np.concatenate([r[int(0.8 * args.episodes):] for r in returns])
    print(f"\nLast 20% of the episodes: mean return {tail.mean():.2f}, {len(last)} doors opened")
    print("| believed safe | doors | mean belief | right | listens before |")
    print("|---|---:|---:|---:|---:|")
    edges = [0.0, 0.5, 0.7, 0.8, 0.9, 0.95, 0.99, 1.0 + 1e-9]
    for lo, hi in zip(edges, edges[1:]):
        m = (last[:, 1] >= lo) & (last[:, 1] < hi)
        if m.any():
            print(f"| [{lo:.2f}, {min(hi, 1.0):.2f}{')' if hi <= 1.0 else ']'} | {int(m.sum())} | "
                  f"{last[m, 1].mean():.3f} | {last[m, 2].mean():.3f} | {last[m, 3].mean():.2f} |")
    if len(last):
        print(f"| all | {len(last)} | {last[:, 1].mean():.3f} | {last[:, 2].mean():.3f} | "
              f"{last[:, 3].mean():.2f} |")


if __name__ == "__main__":
    main()
