#!/usr/bin/env bash
# asad's all-pairs baselines side by side with scipy.sparse.csgraph.shortest_path
# (method D with unweighted=True, and method FW) on the same graphs, in one run.
#   bash benches/scipy_compare.sh [WORLD...]     (default: paper-arm:64 grid:128x128:0.2:1)
# Sets up its own Python environment in target/bench-scipy-venv. Every figure is
# the median of 3 runs; asad's time is the one `asad solve` reports (solving
# only, world construction excluded), scipy's the call alone (graph already
# built). Off-diagonal distances are checked to agree (scipy's diagonal is 0,
# asad's is the shortest cycle, as in the paper's Table 3).
set -euo pipefail
cd "$(dirname "$0")/.."
VENV=target/bench-scipy-venv
if ! "$VENV/bin/python" -c "import numpy, scipy" 2>/dev/null; then
    python3 -m venv "$VENV"
    "$VENV/bin/pip" install -q --disable-pip-version-check numpy scipy
fi
cargo build --release -q
ASAD=${CARGO_TARGET_DIR:-target}/release/asad   # where cargo put it
WORLDS=("$@")
[ ${#WORLDS[@]} -gt 0 ] || WORLDS=(paper-arm:64 grid:128x128:0.2:1)
for W in "${WORLDS[@]}"; do
    tag=$(echo "$W" | tr ':/' '__')
    "$ASAD" world "$W" --transitions --json > "target/bench-$tag-world.json"
    "$ASAD" solve "$W" -o "target/bench-$tag.tbl" > /dev/null
    "$ASAD" export "target/bench-$tag.tbl" --format npy -o "target/bench-$tag-npy" > /dev/null
    for method in bfs floyd-warshall; do
        # Floyd–Warshall is O(N³): skip it where N³ is beyond a few minutes.
        n=$("$VENV/bin/python" -c "import json;print(json.load(open('target/bench-$tag-world.json'))['states'])")
        if [ "$method" = floyd-warshall ] && [ "$n" -gt 5000 ]; then continue; fi
        times=()
        for _ in 1 2 3; do
            # The summary line: "W: N states, A actions, solved by M in 12.3 ms (u16 distances)".
            times+=("$("$ASAD" solve "$W" --method "$method" --memory-limit 65536 | head -n 1 \
                | "$VENV/bin/python" -c 'import re,sys; v,u=re.search(r"in ([0-9.]+) (µs|ms|s) ",sys.stdin.read()).groups(); print(float(v)*{"µs":1e-6,"ms":1e-3,"s":1}[u])')")
        done
        echo "$W asad $method median $(printf '%s\n' "${times[@]}" | sort -g | sed -n 2p) s (n=$n)"
    done
    "$VENV/bin/python" - "target/bench-$tag-world.json" "target/bench-$tag-npy" <<'PY'
import json, sys, time
import numpy as np
from scipy.sparse import csr_matrix
from scipy.sparse.csgraph import shortest_path
world = json.load(open(sys.argv[1]))
labels = world["state_labels"]
index = {l: i for i, l in enumerate(labels)}
n = len(labels)
rows, cols = [], []
for t in world["transitions"]:
    if t["from"] != t["to"]:
        rows.append(index[t["from"]]); cols.append(index[t["to"]])
g = csr_matrix((np.ones(len(rows)), (rows, cols)), shape=(n, n))
g.sum_duplicates()
asad = np.load(sys.argv[2] + "/distances.npy")
asad_labels = json.load(open(sys.argv[2] + "/labels.json"))["states"]
order = [index[l] for l in asad_labels]
for method, kw in (("D", {"unweighted": True}), ("FW", {})):
    if method == "FW" and n > 5000:
        continue
    times = []
    for _ in range(3):
        t0 = time.perf_counter()
        d = shortest_path(g, method=method, directed=True, **kw)
        times.append(time.perf_counter() - t0)
    sub = d[np.ix_(order, order)]
    off = ~np.eye(n, dtype=bool)
    assert np.array_equal(sub[off], asad[off]), "distances differ"
    print(f"{world['world']} scipy {method} median {sorted(times)[1]:.3f} s (n={n}); distances agree")
PY
done
