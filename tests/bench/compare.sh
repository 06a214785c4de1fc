#!/usr/bin/env bash
# Benchmark a base commit and the working tree in one invocation, on the same machine, case by case.
#
#     tests/bench/compare.sh BASE_REF [--rounds N] [auvsim bench options...]
#
# BASE_REF is checked out into a temporary git worktree; it and the working tree each get a fresh
# virtual environment with the same install (pip's cache makes that quick). The two then take turns:
# each round runs `auvsim bench` once for the base and once for the working tree (default 2 rounds,
# base first in odd rounds, second in even ones), so that a machine that gets busier or quieter
# during the invocation weighs on both. Every table is printed as it comes; compare the medians.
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
base_commit=$(git -C "$tmp/base" rev-parse --short HEAD)
work_commit=$(git -C "$repo" rev-parse --short HEAD)$(git -C "$repo" diff --quiet || echo "+changes")

bench() {  # ARM [auvsim bench options...]: from the same directory, so that only the code differs
    local arm=$1
    shift
    (cd "$tmp" && "$tmp/venv-$arm/bin/python" -m auvform.cli bench "$@")
}
for ((i = 1; i <= rounds; i++)); do
    if ((i % 2 == 1)); then
        echo "== round $i: base $base_commit"; bench base "$@"
        echo "== round $i: working tree $work_commit"; bench work "$@"
    else
        echo "== round $i: working tree $work_commit"; bench work "$@"
        echo "== round $i: base $base_commit"; bench base "$@"
    fi
done
