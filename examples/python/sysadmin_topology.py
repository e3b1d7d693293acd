#!/usr/bin/env python3
"""How well FBA-POMCP's belief recovers SysAdmin's topology, from reinvigorations.jsonl.

    fbrl run --domain sysadmin --agent fba-pomcp --runs 30 --episodes 20 ... --out results/sa
    python3 examples/python/sysadmin_topology.py results/sa [more shard folders] \
        --machines 8 --topology ring

For each run the belief after episode e is the last reinvigoration of that run up to the end of
episode e (the particles it made; importance sampling reweights them until the next one). Over
every learned next-status node of every action it reports, averaged over the runs:
  - the probability of the true edge (ring: machine i-1 -> machine i; star: machine 0 -> i),
  - the mean probability of the other candidate edges,
  - the share of particles holding exactly the true parent set (own status + true neighbour),
  - the fraction of nodes whose most common parent set is the true one.
Only the standard library is needed.
"""
import argparse
import json
import math
import os
from collections import defaultdict


def true_parents(i, machines, topology):
    """The names of the true parents of machine i's next status (its own status included)."""
    own = "m%d" % i
    if topology == "ring":
        return {own, "m%d" % ((i - 1) % machines)}
    return {own} if i == 0 else {own, "m0"}


def node_summary(record, machines, topology):
    true_edge, other_edges, exact, most_common, nodes, with_edge = 0.0, 0.0, 0.0, 0, 0, 0
    for node in record["nodes"]:
        i = int(node["node"][1:].rstrip("'"))
        truth = true_parents(i, machines, topology)
        neighbours = truth - {"m%d" % i}
        shares = dict(zip(node["candidates"], node["edge_probability"]))
        others = [p for name, p in shares.items() if name not in neighbours]
        if neighbours:  # the star's server has none: it does not count for the true edge
            true_edge += sum(shares[name] for name in neighbours) / len(neighbours)
            with_edge += 1
        other_edges += sum(others) / len(others) if others else 0.0
        sets = node["parent_sets"]
        exact += sum(s["share"] for s in sets if set(s["parents"]) == truth)
        most_common += 1 if sets and set(sets[0]["parents"]) == truth else 0
        nodes += 1
    if nodes == 0:
        return None
    return (true_edge / with_edge if with_edge else math.nan, other_edges / nodes, exact / nodes,
            most_common / nodes)


def mean_sd(values):
    m = sum(values) / len(values)
    sd = math.sqrt(sum((v - m) ** 2 for v in values) / max(len(values) - 1, 1))
    return m, sd


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("folders", nargs="+", help="experiment folders (shards of one agent)")
    parser.add_argument("--machines", type=int, default=8)
    parser.add_argument("--topology", choices=["ring", "star"], default="ring")
    parser.add_argument("--episodes", default="1,2,5,10,15,20",
                        help="comma-separated episodes (from 1) to report after")
    args = parser.parse_args()

    records = defaultdict(list)
    for folder in args.folders:
        with open(os.path.join(folder, "reinvigorations.jsonl")) as f:
            for line in f:
                r = json.loads(line)
                if r["status"] != "impossible":
                    records[r["run"]].append(r)
    print("| after episode | runs | true edge | other edges | exact true parent set "
          "| true set most common |")
    print("|---:|---:|---:|---:|---:|---:|")
    for episode in (int(e) for e in args.episodes.split(",")):
        rows = []
        for rs in records.values():
            upto = [r for r in rs if r["episode"] < episode]
            if upto:
                s = node_summary(max(upto, key=lambda r: (r["episode"], r["step"])),
                                 args.machines, args.topology)
                if s is not None:
                    rows.append(s)
        if not rows:
            continue
        (te, te_sd), (oe, oe_sd) = mean_sd([r[0] for r in rows]), mean_sd([r[1] for r in rows])
        ex = sum(r[2] for r in rows) / len(rows)
        mc = sum(r[3] for r in rows) / len(rows)
        print("| %d | %d | %.3f ± %.3f | %.3f ± %.3f | %.3f | %.3f |"
              % (episode, len(rows), te, te_sd, oe, oe_sd, ex, mc))


if __name__ == "__main__":
    main()
