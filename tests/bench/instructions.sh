#!/usr/bin/env bash
# Instructions per simulated vehicle-second of a base commit and the working tree, counted by
# callgrind: unlike wall or CPU time, the count does not move with the machine's load.
#
#     tests/bench/instructions.sh BASE_REF [CASE ...]
#
# A CASE is FOLLOWERS:CHANNEL:LONG:SHORT (default: 2:tdma4s:300:30 2:perfect:300:30 2:physical:300:30
# 15:tdma4s:60:10), one of `auvsim bench`'s missions run in-process (`--transport inproc`: the
# vehicles, controllers, link and recording, without Zenoh) for LONG and for SHORT simulated seconds.
# The difference of the two counts is the stepping alone (start-up and imports cancel); it is printed
# per vehicle-second for both arms with their ratio. Both arms run the same mission files, written by
# the working tree's bench. Callgrind runs Python about 50 times slower: the default cases take
# about 20 minutes per arm.
set -euo pipefail
if [[ $# -lt 1 ]]; then
    echo "usage: $0 BASE_REF [FOLLOWERS:CHANNEL:LONG:SHORT ...]" >&2
    exit 2
fi
command -v valgrind >/dev/null || { echo "$0: valgrind is needed (Debian package valgrind)" >&2; exit 2; }
base_ref=$1
shift
cases=("$@")
[[ ${#cases[@]} -gt 0 ]] || cases=(2:tdma4s:300:30 2:perfect:300:30 2:physical:300:30 15:tdma4s:60:10)
repo=$(git -C "$(dirname "$0")" rev-parse --show-toplevel)
tmp=$(mktemp -d)
cleanup() {
    git -C "$repo" worktree remove --force "$tmp/base" >/dev/null 2>&1 || true
    rm -rf "$tmp"
}
trap cleanup EXIT
git -C "$repo" worktree add --detach --quiet "$tmp/base" "$base_ref"
python3 -m venv "$tmp/venv-base"
python3 -m venv "$tmp/venv-work"
"$tmp/venv-base/bin/python" -m pip install --quiet -e "$tmp/base"
"$tmp/venv-work/bin/python" -m pip install --quiet -e "$repo"

count() {  # ARM MISSION: the instructions of one in-process run
    local out="$tmp/out-$1-$(basename "$2" .yaml)"
    PYTHONHASHSEED=0 valgrind --tool=callgrind --callgrind-out-file="$out.cg" \
        "$tmp/venv-$1/bin/python" -m auvform.cli run "$2" --transport inproc --out "$out" --quiet \
        >/dev/null 2>"$out.err" || { cat "$out.err" >&2; exit 1; }
    grep -m1 -E '^(summary|totals):' "$out.cg" | awk '{print $2}'
}

printf '%8s %9s %16s %16s %7s\n' vehicles channel "base Ir/veh-s" "work Ir/veh-s" ratio
for spec in "${cases[@]}"; do
    IFS=: read -r followers channel long short <<<"$spec"
    for d in "$long" "$short"; do
        "$tmp/venv-work/bin/python" - "$followers" "$channel" "$d" "$tmp/m-$followers-$channel-$d.yaml" <<'EOF'
import sys
import yaml
from auvform.experiments.bench import bench_mission
followers, channel, duration, path = int(sys.argv[1]), sys.argv[2], float(sys.argv[3]), sys.argv[4]
open(path, "w").write(yaml.safe_dump(bench_mission(followers, channel, duration)))
EOF
    done
    per=()
    for arm in base work; do
        a=$(count $arm "$tmp/m-$followers-$channel-$long.yaml")
        b=$(count $arm "$tmp/m-$followers-$channel-$short.yaml")
        per+=("$(( (a - b) / ((followers + 1) * (long - short)) ))")
    done
    printf '%8d %9s %16d %16d %7.3f\n' $((followers + 1)) "$channel" "${per[0]}" "${per[1]}" \
        "$(python3 -c "print(${per[1]} / ${per[0]})")"
done
