#!/usr/bin/env python3
"""The cost of driving an agent from a Python loop, against `fbrl run` (CPU time).

Plays the same experiment twice: `fbrl run` (one run, one thread) and the Python loop of
fbrl.agents.run_episode with the runner's seeds; checks the returns are identical, and prints the
CPU time of each (the child process's user + system time; the loop's process time, from the
construction of the domain to the end of the last episode).

    PYTHONPATH=build/release/python python3 bench/python/loop_overhead.py build/release/apps/fbrl
"""

import os
import resource
import subprocess
import sys
import tempfile
import time

from fbrl import agents, domains, experiments

DOMAIN = dict(tiger_features=7)
AGENT = dict(particles=1000, simulations=1000)
EPISODES, SEED = int(os.environ.get("EPISODES", "200")), 5


def cli_seconds(exe, out):
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    subprocess.run([exe, "run", "--domain", "factored-tiger", "--agent", "fba-pomcp", "--runs", "1",
                    "--episodes", str(EPISODES), "--seed", str(SEED), "--tiger-features", "7",
                    "--particles", "1000", "--simulations", "1000", "--threads", "1", "--quiet",
                    "--out", out], check=True, stdout=subprocess.DEVNULL)
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    return (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)


def python_seconds():
    t0 = time.process_time()
    env_seed, agent_seed = experiments.run_seeds(SEED, 0)
    env = domains.make("factored-tiger", **DOMAIN)
    agent = agents.make("fba-pomcp", env, seed=agent_seed, **AGENT)
    returns = [agents.run_episode(agent, env, seed=env_seed if e == 0 else None)
               for e in range(EPISODES)]
    return time.process_time() - t0, returns


def main():
    exe = sys.argv[1] if len(sys.argv) > 1 else "fbrl"
    with tempfile.TemporaryDirectory() as tmp:
        out = os.path.join(tmp, "cli")
        c = cli_seconds(exe, out)
        p, returns = python_seconds()
        assert returns == experiments.load(out).returns[0].tolist(), "returns differ"
    print(f"fbrl run:     {c:.2f} s CPU")
    print(f"Python loop:  {p:.2f} s CPU  ({100 * (p / c - 1):+.1f}%), returns identical")


if __name__ == "__main__":
    main()
