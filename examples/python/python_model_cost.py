#!/usr/bin/env python3
"""What a Python generative model costs: POMCP on classic Tiger written in Python
(fbrl.agents.PythonModelAgent) against the built-in C++ Tiger, per simulated step.

    PYTHONPATH=build/release/python python3 examples/python/python_model_cost.py \
        [--simulations 2000] [--repeats 5]

Run it on a quiet machine: it prints wall-clock times (the median of the repeats) and the ratio.
"""

import argparse
import statistics
import time

from fbrl import agents, domains


def step(state, action, rng):
    if action == 2:
        return state, state if rng.uniform() < 0.85 else 1 - state, -1.0, False
    return state, 0, (-100.0 if action == state else 10.0), True


def timed(make_agent, repeats):
    out = []
    for r in range(repeats):
        agent = make_agent(r)
        t = time.perf_counter()
        agent.act()
        seconds = time.perf_counter() - t
        out.append((seconds, agent.root_statistics))
    return out


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--simulations", type=int, default=2000, help="(%(default)s)")
    ap.add_argument("--repeats", type=int, default=5, help="(%(default)s)")
    ap.add_argument("--depth", type=int, default=30, help="search depth (%(default)s)")
    args = ap.parse_args()
    python = timed(lambda r: agents.PythonModelAgent(
        step, lambda rng: int(rng.below(2)), 3, particles=100, simulations=args.simulations,
        exploration=110.0, max_depth=args.depth, seed=r + 1), args.repeats)
    env = domains.make("tiger", horizon=args.depth)
    cpp = timed(lambda r: agents.make("pomcp", env, seed=r + 1, particles=100,
                                      simulations=args.simulations, exploration=110.0),
                args.repeats)
    py_s = statistics.median(s for s, _ in python)
    cpp_s = statistics.median(s for s, _ in cpp)
    print(f"| model | seconds per search ({args.simulations} simulations) |")
    print("|---|---:|")
    print(f"| Python step | {py_s:.4f} |")
    print(f"| C++ Tiger | {cpp_s:.4f} |")
    print(f"ratio: {py_s / cpp_s:.0f}x (the same problem at the same settings, so about the "
          "cost ratio per simulated step; the draws differ)")


if __name__ == "__main__":
    main()
