#!/usr/bin/env python3
"""fbrl.bn.bd_score on a 1000 x 37 numpy array against the C++ call (BM_BDScoreAlarmSized).

Builds the same data as bench/micro/bn_bench.cpp's alarm_like_data(1000) (the same engine and
draws, through fbrl.bn.Rng) and the same structure (node i has parents i+1..i+3), then times
bd_score(array, parents) in CPU time. Compare with

    build/release/bench/micro/fbrl_bn_bench --benchmark_filter=BDScoreAlarmSized

(its `total` counter equals the total printed here).

    PYTHONPATH=build/release/python python3 bench/python/bd_score_overhead.py
"""

import time

import numpy as np

import fbrl.bn as bn


def alarm_like_data(rows):
    rng = bn.Rng(3)
    cards = [2 + rng.below(3) for _ in range(37)]
    data = np.empty((rows, 37), dtype=np.int32)
    for r in range(rows):
        for c in range(37):
            data[r, c] = rng.below(cards[c])
    return data


def main():
    data = alarm_like_data(1000).astype(np.int64)  # numpy's default integer type
    parents = [[i + k for k in range(1, 4) if i + k < 37] for i in range(37)]
    total = bn.bd_score(data, parents).total
    best = float("inf")
    for _ in range(5):
        n = 200
        t0 = time.process_time()
        for _ in range(n):
            bn.bd_score(data, parents)
        best = min(best, (time.process_time() - t0) / n)
    print(f"total {total:.6f}")
    print(f"bd_score(1000 x 37 int64 array): {best * 1e6:.0f} us CPU per call (best of 5 x 200)")


if __name__ == "__main__":
    main()
