"""Loads `asad export --format npy` output with numpy and checks it against
the paper's Tables 3 and 4 (a learned paper-graph table, exact after
learning). Usage: python check_npy_export.py DIR"""
import json
import sys

import numpy as np

out = sys.argv[1]
dist = np.load(f"{out}/distances.npy")
best = np.load(f"{out}/best_actions.npy")
labels = json.load(open(f"{out}/labels.json"))
states, actions = labels["states"], labels["actions"]

assert dist.dtype == np.float64 and dist.shape == (5, 5), (dist.dtype, dist.shape)
assert best.dtype == np.int16 and best.shape == (5, 5), (best.dtype, best.shape)
assert labels["schema"] == "asad.export.v1"
assert sorted(states) == ["A", "B", "C", "D", "E"], states

# Table 3 (rows: sources, columns: goals) and Table 4 (best action labels).
TABLE3 = [[1, 4, 3, 2, 1], [1, 1, 4, 3, 2], [2, 1, 3, 2, 1], [3, 2, 1, 2, 1], [4, 3, 2, 1, 1]]
TABLE4 = ["12222", "12111", "11222", "11122", "11112"]
for i, s in enumerate("ABCDE"):
    for j, g in enumerate("ABCDE"):
        r, c = states.index(s), states.index(g)
        assert dist[r, c] == TABLE3[i][j], (s, g, dist[r, c], TABLE3[i][j])
        assert actions[best[r, c]] == TABLE4[i][j], (s, g, best[r, c], TABLE4[i][j])
assert np.isfinite(dist).all() and (best >= 0).all()
print(f"numpy {np.__version__} read {out}: 25 distances and 25 best actions match Tables 3 and 4")
