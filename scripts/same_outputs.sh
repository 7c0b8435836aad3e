#!/usr/bin/env bash
# Checks that two asad binaries produce the same files and the same output:
# tables, checkpoints, curves, pictures, exports and every `--json` report,
# with timing fields (seconds, rates, table sizes in memory aside) removed.
#
#   scripts/same_outputs.sh OLD_ASAD NEW_ASAD
#
# Use it around a refactor that must not change behaviour: build the old
# binary, copy it away, build the new one, run this. It prints each command
# whose output differs and exits 1 if any does.
set -euo pipefail
[ $# -eq 2 ] || { echo "usage: $0 OLD_ASAD NEW_ASAD" >&2; exit 2; }
old=$(realpath "$1")
new=$(realpath "$2")
repo=$(cd "$(dirname "$0")/.." && pwd)
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT

# One command per line; `asad` is replaced by the binary under test, which
# runs in a directory of its own (files are compared afterwards).
commands=$(cat <<EOF
asad learn paper-graph -o pg.tbl --json
asad learn paper-graph --rule paper --explore different --steps 500 -o pg-paper.tbl --json
asad learn paper-graph --rule bellman --explore random --steps 2000 --seed 1 -o pg-bellman.tbl --json
asad learn paper-arm:20 --rule forward --explore frontier --until-exact --curve arm20.csv -o arm20.tbl --json
asad learn paper-arm:20 --rule both --explore least-tried --steps 30000 --seed 3 -o arm20-both.tbl --json
asad learn paper-arm:20 --rule model --explore anneal --steps 20000 --seed 4 -o arm20-model.tbl --json
asad learn paper-arm:20 --rule paper --explore random --steps 40000 --no-consolidate --seed 5 -o arm20-paper.tbl --json
asad learn grid:12x12:0.2:7 --until-stable 3000 --steps 50000 -o grid.tbl --json
asad learn grid:10x10:0.1:2:wrap --rule bellman --explore frontier --steps 20000 --checkpoint grid.ckpt --checkpoint-every 4096 --json
asad learn --resume grid.ckpt --steps 30000 -o grid-resumed.tbl --json
asad learn $repo/tests/data/arena.map --until-exact -o arena.tbl --json
asad learn $repo/tests/data/arena.map:4 --rule both --steps 20000 --seed 2 -o arena4.tbl --json
asad learn $repo/tests/data/tiny-arm.toml --until-exact -o tiny.tbl --json
asad learn $repo/examples/paper-graph.txt --rule bellman --steps 800 --start C --json
asad learn paper-arm:20 --threads 1 --steps 20000 -o arm20-t1.tbl --json
asad eval arm20.tbl --json
asad eval arena.tbl --scen $repo/tests/data/arena.map.scen --json
asad eval pg-paper.tbl --json
asad query pg.tbl C E --json
asad query arm20.tbl 3,4 10,12 --json
asad solve paper-graph --json
asad solve paper-graph --method floyd-warshall --json
asad solve paper-arm:20 -o arm20-solved.tbl --json
asad world paper-arm:20 --json
asad world $repo/tests/data/arena.map --json
asad render arm20.tbl --from 3,4 --to 10,12 --view both -o arm20.png
asad render grid.tbl -o grid.png
asad export arm20.tbl --format npy -o arm20-npy
asad compare paper-arm:10 --rules paper,bellman,model --explore random,frontier --seeds 2 --json -o cmp.png
EOF
)

run_all() {
    local bin=$1 dir=$2
    mkdir -p "$dir"
    local i=0
    while IFS= read -r line; do
        [ -n "$line" ] || continue
        i=$((i + 1))
        (cd "$dir" && eval "${line/#asad/$bin}") >"$dir/out.$i" 2>"$dir/err.$i" || echo "exit $?" >>"$dir/err.$i"
    done <<<"$commands"
}

run_all "$old" "$work/old"
run_all "$new" "$work/new"

# Timings and in-memory sizes are not behaviour.
normalize() {
    python3 - "$1" <<'PY'
import json, sys
drop = {"seconds", "steps_per_second", "ns_per_state_step", "learn_seconds",
        "solve_seconds", "eval_seconds", "elapsed", "table_bytes", "median_us_per_step"}
def clean(v):
    if isinstance(v, dict):
        return {k: clean(x) for k, x in v.items() if k not in drop and not k.endswith("_seconds")}
    if isinstance(v, list):
        return [clean(x) for x in v]
    return v
text = open(sys.argv[1]).read()
try:
    print(json.dumps(clean(json.loads(text)), sort_keys=True, indent=1))
except ValueError:
    print(text)
PY
}

status=0
i=0
while IFS= read -r line; do
    [ -n "$line" ] || continue
    i=$((i + 1))
    if ! diff -q <(normalize "$work/old/out.$i") <(normalize "$work/new/out.$i") >/dev/null; then
        echo "DIFFERENT output: $line"
        diff <(normalize "$work/old/out.$i") <(normalize "$work/new/out.$i") | head -20 || true
        status=1
    fi
    if ! diff -q "$work/old/err.$i" "$work/new/err.$i" >/dev/null; then
        echo "different stderr (exit status or messages): $line"
        diff "$work/old/err.$i" "$work/new/err.$i" | head -10 || true
    fi
done <<<"$commands"

# Every file either binary wrote, byte for byte (checkpoints aside).
while IFS= read -r f; do
    rel=${f#"$work/old/"}
    # A checkpoint carries its run's learning time; the resumed run's table
    # (grid-resumed.tbl) checks what it holds.
    case "$rel" in out.* | err.* | *.ckpt) continue ;; esac
    if [ ! -e "$work/new/$rel" ]; then
        echo "MISSING in new: $rel"
        status=1
    elif ! cmp -s "$f" "$work/new/$rel"; then
        echo "DIFFERENT file: $rel"
        status=1
    fi
done < <(find "$work/old" -type f | sort)
[ $status -eq 0 ] && echo "same outputs: $i commands, every file byte-identical"
exit $status
