"""The first seconds: asad's paper rule against a numba peer, in one run.

    python benches/numba_peer.py [ASAD] [--steps 60000] [--runs 5]

The peer is the paper's rule as a compiled O(N) loop per step, the way a
researcher would write it in numba: it allocates its int32 distance and
int8 action tables inside the timed call, and keeps a timestamp per state
(time since = t - last departure). It walks the same world (the transitions
`asad world W --transitions --json` lists) with uniformly random actions
from its own seed, for the same number of steps, from the same start.
asad's side is `asad learn W --rule paper --explore random --no-consolidate
--steps S --json`, its learning `seconds` (a fresh run: the table is
allocated and filled inside them too). Both: the median of --runs runs,
after one warm-up (numba's compilation is not timed). benches/first_seconds.sh
makes the venv with numba and runs this.
"""

import argparse
import json
import statistics
import subprocess
import time

import numpy as np
from numba import njit


@njit(cache=False)
def paper_rule(succ, start, actions):
    n = succ.shape[0]
    never = np.int32(-(2**30))  # a departure that is never shorter (t stays below 2**30)
    dist = np.full((n, n), np.iinfo(np.int32).max, np.int32)  # [goal, source]
    best = np.full((n, n), -1, np.int8)
    last_departure = np.full(n, never, np.int32)
    last_action = np.full(n, -1, np.int8)
    s = start
    t = np.int32(0)
    for a in actions:
        last_departure[s] = t
        last_action[s] = a
        s2 = succ[s, a]
        t += np.int32(1)
        row = dist[s2]
        brow = best[s2]
        # One contiguous pass over every state, branch-free in the compare,
        # so that LLVM can vectorise it; unvisited states never improve.
        for x in range(n):
            since = t - last_departure[x]
            if since < row[x]:
                row[x] = since
                brow[x] = last_action[x]
        s = s2
    return dist, best


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("asad", nargs="?", default="target/release/asad")
    ap.add_argument("--world", default="paper-arm:64")
    ap.add_argument("--steps", type=int, default=60000)
    ap.add_argument("--runs", type=int, default=5)
    args = ap.parse_args()

    world = json.loads(
        subprocess.run([args.asad, "world", args.world, "--transitions", "--json"], check=True, capture_output=True).stdout
    )
    labels = world["state_labels"]
    index = {s: i for i, s in enumerate(labels)}
    actions = {a: i for i, a in enumerate(world["actions"])}
    succ = np.zeros((len(labels), len(actions)), np.int32)
    for tr in world["transitions"]:
        succ[index[tr["from"]], actions[tr["action"]]] = index[tr["to"]]

    learn = [args.asad, "learn", args.world, "--rule", "paper", "--explore", "random", "--no-consolidate",
             "--steps", str(args.steps), "--json"]
    first = json.loads(subprocess.run(learn, check=True, capture_output=True).stdout)
    start = index[first["start"]]
    rng = np.random.default_rng(0)
    walk = rng.integers(0, len(actions), size=args.steps).astype(np.int8)
    paper_rule(succ, start, walk[:10])  # compile

    asad_s, peer_s = [], []
    for _ in range(args.runs):  # in turn, so that drift hits both
        out = json.loads(subprocess.run(learn, check=True, capture_output=True).stdout)
        asad_s.append(out["seconds"])
        t0 = time.perf_counter()
        paper_rule(succ, start, walk)
        peer_s.append(time.perf_counter() - t0)
    a, p = statistics.median(asad_s), statistics.median(peer_s)
    n = len(labels)
    print(f"{args.world}: {n} states, {args.steps} steps, paper rule, random actions, median of {args.runs}")
    print(f"  asad learning seconds  {a:.4f} s   ({a / args.steps / first['states_discovered'] * 1e9:.2f} ns per state-step)")
    print(f"  numba peer             {p:.4f} s")
    print(f"  ratio asad / numba     {a / p:.2f}")


if __name__ == "__main__":
    main()
