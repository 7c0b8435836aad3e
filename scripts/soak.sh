#!/usr/bin/env bash
# Soak test (not part of CI): a long learn run with periodic checkpoints,
# run twice, once straight and once interrupted by SIGINT half-way and
# resumed; the two table files must be identical, and the invariants of the
# final table are checked against the exact solution.
#
#   STEPS=1000000000 WORLD=paper-arm:36 scripts/soak.sh
#
# Environment: STEPS (default 1e9), WORLD (paper-arm:36), SEED (1),
# RULE (bellman), EXPLORE (random), OUT (target/soak), ASAD (the binary;
# default: cargo build --release and use it).
set -euo pipefail
cd "$(dirname "$0")/.."
STEPS=${STEPS:-1000000000}
WORLD=${WORLD:-paper-arm:36}
SEED=${SEED:-1}
RULE=${RULE:-bellman}
EXPLORE=${EXPLORE:-random}
OUT=${OUT:-target/soak}
if [ -z "${ASAD:-}" ]; then
  cargo build --release --locked -q
  ASAD=${CARGO_TARGET_DIR:-target}/release/asad
fi
mkdir -p "$OUT"
rm -f "$OUT"/straight.* "$OUT"/resumed.* "$OUT"/run.ckpt
common=(learn "$WORLD" --steps "$STEPS" --seed "$SEED" --rule "$RULE" --explore "$EXPLORE" --checkpoint-secs 60)

echo "== straight run: $WORLD, $STEPS steps, checkpoint every 60 s"
t0=$(date +%s)
"$ASAD" "${common[@]}" --checkpoint "$OUT/straight.ckpt" -o "$OUT/straight.tbl" --json > "$OUT/straight.json"
t1=$(date +%s)
straight_secs=$((t1 - t0))
echo "   $(python3 -c "import json; v=json.load(open('$OUT/straight.json')); print(f\"{v['steps']} steps in {v['seconds']:.1f} s, {v['steps_per_second']:.3g} steps/s, exact {v['evaluation']['fraction_exact']}\")")"

echo "== interrupted run: SIGINT after $((straight_secs / 2)) s, then --resume"
"$ASAD" "${common[@]}" --checkpoint "$OUT/run.ckpt" -o "$OUT/resumed.tbl" > /dev/null 2> "$OUT/interrupt.txt" &
pid=$!
sleep $((straight_secs / 2))
kill -INT "$pid"
set +e
wait "$pid"
code=$?
set -e
cat "$OUT/interrupt.txt"
[ "$code" = 130 ] || { echo "FAIL: exit code $code, expected 130"; exit 1; }
"$ASAD" eval "$OUT/run.ckpt" --no-walks --json > "$OUT/interrupted-checkpoint-eval.json"
"$ASAD" learn --resume "$OUT/run.ckpt" --json > "$OUT/resumed.json"

echo "== checks"
cmp "$OUT/straight.tbl" "$OUT/resumed.tbl" && echo "   straight and interrupted+resumed tables are identical ($(stat -c %s "$OUT/straight.tbl") bytes)"
"$ASAD" eval "$OUT/straight.tbl" --json > "$OUT/straight-eval.json"
"$ASAD" eval "$OUT/run.ckpt" --no-walks --json > "$OUT/final-checkpoint-eval.json"
python3 - "$OUT" <<'PY'
import json, sys
out = sys.argv[1]
s, r, e = (json.load(open(f"{out}/{n}.json")) for n in ("straight", "resumed", "straight-eval"))
ev = e["evaluation"]
checks = {
    "steps done": s["steps"] == r["steps"] == s["max_steps"],
    "no entry below the truth": ev["pairs_below_truth"] == 0,
    "every reachable pair exact": ev["pairs_exact"] == ev["pairs"],
    "every exploit walk optimal": ev["walks_optimal"] == ev["pairs"],
    "final checkpoint at the last step": json.load(open(f"{out}/final-checkpoint-eval.json"))["steps"] == s["steps"],
}
for name, ok in checks.items():
    print(f"   {'ok  ' if ok else 'FAIL'} {name}")
print(f"   straight: {s['seconds']:.1f} s learning, {s['steps_per_second']:.3g} steps/s; resumed at step {r['resumed_at']}")
sys.exit(0 if all(checks.values()) else 1)
PY
