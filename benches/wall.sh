#!/usr/bin/env bash
# The time a user waits: whole commands, wall time and peak memory, the two
# sides of each comparison run one after the other in this one run, and
# their ratios printed. Figures: docs/benchmarks.md ("The whole command").
#
#   benches/wall.sh [WORLD ...]     # default: paper-arm:64 grid:128x128:0.2:1
#   ASAD=path/to/asad benches/wall.sh grid:256x256:0.25:1   # ~49,000 states, ~7 GB, minutes
#   RUNS=3 benches/wall.sh          # median of 3 pairs (default 1)
#   STEPS=3000000 benches/wall.sh grid:256x256:0.25:1   # --steps for learn (the default,
#                                   # 100,000, is too few for ~50,000 states to become exact)
#
# For each world:
#   learn W --until-exact -o t.tbl   vs  solve W          (model-free vs the known model)
#   learn W --until-exact -o t.tbl   vs  solve W -o s.tbl (both pay for saving the table)
#   learn W -o t.tbl (fixed steps)   vs  solve W          (final evaluation included)
#   eval t.tbl                       vs  solve W
#   learn --until-exact --threads 1  vs  --threads 2      (the parts that split over the cores)
#   the same two without -o                                (the pipeline alone: walk,
#                                                           consolidation, evaluation; no save)
#   peak RSS of learn                vs  the table's bytes (table_bytes in --json)
set -euo pipefail
cd "$(dirname "$0")/.."
built=${CARGO_TARGET_DIR:-target}/release/asad   # where cargo puts it
ASAD=${ASAD:-$built}
RUNS=${RUNS:-1}
steps=()
[ -z "${STEPS:-}" ] || steps=(--steps "$STEPS")
if [ "${ASAD}" = "$built" ]; then
    cargo build --release --locked -q
fi
worlds=("$@")
[ ${#worlds[@]} -gt 0 ] || worlds=(paper-arm:64 grid:128x128:0.2:1)
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT

# run NAME CMD...: median wall seconds and peak KiB of RUNS runs -> $tmp/NAME.{s,kb}
run() {
    local name=$1
    shift
    local walls=() peaks=()
    for _ in $(seq "$RUNS"); do
        /usr/bin/time -f "%e %M" -o "$tmp/time" "$@" >"$tmp/$name.out" 2>"$tmp/$name.err" || {
            echo "failed: $*" >&2
            cat "$tmp/$name.err" >&2
            exit 1
        }
        local wall peak
        read -r wall peak <"$tmp/time"
        walls+=("$wall")
        peaks+=("$peak")
    done
    printf '%s\n' "${walls[@]}" | sort -g | awk '{a[NR]=$1} END {print a[int((NR+1)/2)]}' >"$tmp/$name.s"
    printf '%s\n' "${peaks[@]}" | sort -g | awk '{a[NR]=$1} END {print a[int((NR+1)/2)]}' >"$tmp/$name.kb"
}
ratio() { awk -v a="$(cat "$tmp/$1.s")" -v b="$(cat "$tmp/$2.s")" 'BEGIN {printf "%.2f", a / b}'; }
show() { printf '  %-44s %8.2f s %8.0f MB\n' "$1" "$(cat "$tmp/$2.s")" "$(($(cat "$tmp/$2.kb") / 1024))"; }
json_field() { python3 -c "import json,sys; print(json.load(open(sys.argv[1]))[sys.argv[2]])" "$1" "$2"; }

echo "asad $(${ASAD} --version 2>/dev/null | cut -d' ' -f2) on $(nproc) cores, $(date -u +%F), median of ${RUNS}"
for w in "${worlds[@]}"; do
    echo "== ${w}"
    run solve "${ASAD}" solve "$w"
    run solve_o "${ASAD}" solve "$w" -o "$tmp/s.tbl"
    run exact "${ASAD}" learn "$w" "${steps[@]}" --until-exact -o "$tmp/t.tbl" --force --json
    cp "$tmp/exact.out" "$tmp/exact.json"
    run fixed "${ASAD}" learn "$w" "${steps[@]}" -o "$tmp/f.tbl" --force --json
    run eval "${ASAD}" eval "$tmp/t.tbl"
    run one "${ASAD}" learn "$w" "${steps[@]}" --until-exact --threads 1 -o "$tmp/t1.tbl" --force --json
    cp "$tmp/one.out" "$tmp/one.json"
    run plain "${ASAD}" learn "$w" "${steps[@]}" --until-exact
    run plain1 "${ASAD}" learn "$w" "${steps[@]}" --until-exact --threads 1
    show "solve W" solve
    show "solve W -o s.tbl" solve_o
    show "learn W --until-exact -o t.tbl" exact
    show "learn W -o t.tbl (fixed --steps)" fixed
    show "eval t.tbl" eval
    show "learn W --until-exact --threads 1" one
    show "learn W --until-exact (no -o)" plain
    show "learn W --until-exact --threads 1 (no -o)" plain1
    table=$(json_field "$tmp/exact.json" table_bytes)
    learning=$(json_field "$tmp/exact.json" seconds)
    learning1=$(json_field "$tmp/one.json" seconds)
    echo "  learning (seconds in --json): $(printf %.2f "$learning") s; with --threads 1: $(printf %.2f "$learning1") s"
    echo "  stopped: $(json_field "$tmp/exact.json" stopped) at step $(json_field "$tmp/exact.json" steps), $(json_field "$tmp/exact.json" states_discovered) states"
    echo "  ratio learn --until-exact / solve:      $(ratio exact solve)"
    echo "  ratio learn (fixed steps) / solve:      $(ratio fixed solve)"
    echo "  ratio learn --until-exact -o / solve -o: $(ratio exact solve_o)   (both save the table)"
    echo "  ratio eval / solve:                     $(ratio eval solve)"
    echo "  speed-up --threads 2 over --threads 1:  $(ratio one exact)"
    echo "  the same without -o (no save):          $(ratio plain1 plain)   ($(cat "$tmp/plain1.s") s / $(cat "$tmp/plain.s") s)"
    echo "  ratio learn --until-exact / solve, no -o: $(ratio plain solve)"
    awk -v kb="$(cat "$tmp/exact.kb")" -v t="$table" \
        'BEGIN {printf "  peak RSS of learn / table bytes:        %.2f (%.0f MB / %.0f MB)\n", kb * 1024 / t, kb / 1024, t / 1048576}'
    cmp -s "$tmp/t.tbl" "$tmp/t1.tbl" && echo "  tables with 1 and 2 threads: byte-identical" || echo "  tables with 1 and 2 threads: DIFFERENT"
done
