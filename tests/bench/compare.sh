#!/usr/bin/env bash
# Benchmark a base commit and the working tree in one invocation, on the same machine, case by case.
#
#     tests/bench/compare.sh BASE_REF [--rounds N] [auvsim bench options...]
#
# BASE_REF is checked out into a temporary git worktree; it and the working tree each get a fresh
# virtual environment with the same install (pip's cache makes that quick). One harness measures both:
# the working tree's `auvsim bench --json`, with `--python` pointing at the arm's interpreter, so every
# run under test (in process and over Zenoh) is the arm's code, and the timing, CPU sampling, RSS and
# log reading are the same for both. The arms take turns: each round runs the bench once for the base
# and once for the working tree (default 2 rounds, base first in odd rounds, second in even ones), so
# that a machine that gets busier or quieter during the invocation weighs on both. Each round's JSON
# goes to $COMPARE_OUT (default: a temporary folder, removed) and a one-line summary per case is
# printed; at the end, a table per case: the medians over rounds of both arms and work/base ratios of
# the stepping real-time factor and of CPU per vehicle-tick (a ratio above 1 is faster, below 1 less
# CPU).
set -euo pipefail
if [[ $# -lt 1 ]]; then
    echo "usage: $0 BASE_REF [--rounds N] [auvsim bench options...]" >&2
    exit 2
fi
base_ref=$1
shift
rounds=2
if [[ ${1:-} == --rounds ]]; then
    rounds=$2
    shift 2
fi
repo=$(git -C "$(dirname "$0")" rev-parse --show-toplevel)
tmp=$(mktemp -d)
out=${COMPARE_OUT:-$tmp/results}
mkdir -p "$out"
cleanup() {
    git -C "$repo" worktree remove --force "$tmp/base" >/dev/null 2>&1 || true
    rm -rf "$tmp"
}
trap cleanup EXIT
git -C "$repo" worktree add --detach --quiet "$tmp/base" "$base_ref"
# Both arms get a fresh environment with the same (base) install, so that only the code differs.
for arm in base work; do
    python3 -m venv "$tmp/venv-$arm"
done
"$tmp/venv-base/bin/python" -m pip install --quiet -e "$tmp/base"
"$tmp/venv-work/bin/python" -m pip install --quiet -e "$repo"
# An editable install compiles nothing, and where PYTHONDONTWRITEBYTECODE is set every process of a
# run would compile the package again (some 80 ms of CPU per agent): compile both arms once.
"$tmp/venv-base/bin/python" -m compileall -q "$tmp/base/services" >/dev/null
"$tmp/venv-work/bin/python" -m compileall -q "$repo/services" >/dev/null
base_commit=$(git -C "$tmp/base" rev-parse --short HEAD)
work_commit=$(git -C "$repo" rev-parse --short HEAD)$(git -C "$repo" diff --quiet || echo "+changes")
echo "base $base_commit, working tree $work_commit, $rounds rounds; results in $out"

summary() {  # FILE: one line per case
    "$tmp/venv-work/bin/python" - "$1" <<'EOF'
import json, sys
for c in json.load(open(sys.argv[1])):
    pdr = "-" if c["pdr"] is None else f"{c['pdr']:.3f}"
    print(f"  {c['vehicles']:>3} {c['channel']:>8}: stepping {c['stepping_s']:7.2f} s, {c['rtf']:7.0f}x, "
          f"CPU {c['cpu_us_per_vehicle_tick']:6.0f} us/vehicle-tick, start-up {c['startup_s']:5.1f} s, "
          f"agent RSS {c['rss_max_mb']:4.0f} MB, PDR {pdr}")
EOF
}

bench() {  # ARM ROUND [auvsim bench options...]: from the same directory, so that only the code differs
    local arm=$1 round=$2
    shift 2
    local file="$out/round$round-$arm.json"
    (cd "$tmp" && "$tmp/venv-work/bin/python" -m auvform.cli bench --json --python "$tmp/venv-$arm/bin/python" \
        "$@" >"$file")
    summary "$file"
}
for ((i = 1; i <= rounds; i++)); do
    if ((i % 2 == 1)); then
        echo "== round $i: base $base_commit"; bench base "$i" "$@"
        echo "== round $i: working tree $work_commit"; bench work "$i" "$@"
    else
        echo "== round $i: working tree $work_commit"; bench work "$i" "$@"
        echo "== round $i: base $base_commit"; bench base "$i" "$@"
    fi
done

"$tmp/venv-work/bin/python" - "$out" "$rounds" "$base_commit" "$work_commit" <<'EOF'
import json, statistics, sys
from pathlib import Path

out, rounds, base, work = Path(sys.argv[1]), int(sys.argv[2]), sys.argv[3], sys.argv[4]
arms = {arm: [json.loads((out / f"round{i}-{arm}.json").read_text()) for i in range(1, rounds + 1)]
        for arm in ("base", "work")}
keys = [(c["vehicles"], c["channel"]) for c in arms["base"][0]]


def median(arm, key, field):
    values = [c[field] for r in arms[arm] for c in r if (c["vehicles"], c["channel"]) == key
              and c.get(field) is not None]
    return statistics.median(values) if values else None


print(f"\nmedians over {rounds} rounds; ratio = working tree {work} / base {base}")
print(f"{'vehicles':>8} {'channel':>9} | {'RTF base':>9} {'RTF work':>9} {'ratio':>6} | "
      f"{'CPU us/vtick base':>17} {'work':>6} {'base/work':>9} | {'start-up s':>11} | {'agent RSS MB':>12}")
for key in keys:
    rb, rw = median("base", key, "rtf"), median("work", key, "rtf")
    cb, cw = (median("base", key, "cpu_us_per_vehicle_tick"), median("work", key, "cpu_us_per_vehicle_tick"))
    sb, sw = median("base", key, "startup_s"), median("work", key, "startup_s")
    mb, mw = median("base", key, "rss_max_mb"), median("work", key, "rss_max_mb")
    print(f"{key[0]:>8} {key[1]:>9} | {rb:>8.0f}x {rw:>8.0f}x {rw / rb:>6.2f} | {cb:>17.0f} {cw:>6.0f} "
          f"{cb / cw:>9.2f} | {sb:>5.1f} {sw:>5.1f} | {mb:>5.0f} {mw:>6.0f}")
print("ratio: stepping RTF, working tree over base (above 1: faster); base/work: CPU per vehicle-tick, "
      "base over working tree (above 1: less CPU).")
EOF
