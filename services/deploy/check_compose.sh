#!/usr/bin/env bash
# Build the auvsim image, run a mission with docker compose (Docker's or Podman's), and check that the
# recorder's log gives exactly the metrics of an in-process run of the same mission.
#
#   services/deploy/check_compose.sh [--tls] [--no-build] [--router zenohd|auvsim] [MISSION]
#
# MISSION (default mission/formation_change_acoustic.yaml) is a file under mission/, relative to the
# repository root, run in lockstep. Exit 0 only when `auvsim analyze --json` of the compose run's log
# equals that of `auvsim run --transport inproc` (all but the file name). Exit 1 when the check
# fails, 2 on a usage error. Needs the auvform package on the host (the project's virtual
# environment): it generates the compose files, makes the reference run and compares.
#
#   --tls          mutual TLS and the router's access control (services/deploy/docker-compose.tls.yml,
#                  certificates from gen_certs.sh); also checks that an agent container without a
#                  certificate is refused by the router
#   --no-build     check the image auvform:$AUVSIM_TAG as it is instead of building it
#   --router R     zenohd: the eclipse/zenoh router of docker-compose.yml; auvsim: `auvsim router`
#                  from the auvsim image (services/deploy/docker-compose.router*.yml). Default: zenohd
#                  when its image is present or can be pulled, else auvsim.
#
# Environment:
#   AUVSIM_ENGINE        docker or podman (default: docker if its engine answers, else podman)
#   AUVSIM_COMPOSE       the compose command (default: `docker compose` or docker-compose; podman-compose)
#   AUVSIM_BASE_IMAGE    the image's PYTHON_IMAGE. Default: the Dockerfile's, when present or pullable,
#                        else one built from Debian's packages with mmdebstrap (also when set to
#                        "debian"), kept as localhost/auvsim-python:bookworm and reused
#   AUVSIM_DEBIAN_MIRROR the mirror for mmdebstrap (default: the first Debian mirror apt uses here)
#   AUVSIM_TAG           tag of the image built and checked (default latest: the one docker-compose.yml runs)
#   AUVSIM_UID           uid of the image's user (default: yours, or 1000 as root)
#   ZENOH_VERSION        tag of eclipse/zenoh (default 1.10.2)
#   AUVSIM_CHECK_TIMEOUT seconds to wait for the recorder (default 600)
#
# The build sees the machine's pip configuration (`pip config list`, PIP_* variables) and CA bundle
# only as build secrets (see services/docker/Dockerfile). The run uses a temporary project folder
# (compose files, runs/, certificates); it and every container and network of the run are removed
# on exit, pass or fail. The image built is kept: it is the one `docker compose up` runs.
set -euo pipefail

ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/../.." && pwd)"
DEFAULT_MISSION=mission/formation_change_acoustic.yaml
DEBIAN_IMAGE=localhost/auvsim-python:bookworm
DEBIAN_PACKAGES=python3,python3-venv,python-is-python3,ca-certificates

say() { echo "check_compose: $*" >&2; }
usage_error() { echo "check_compose: $*" >&2; exit 2; }
fail() { echo "check_compose: FAIL: $*" >&2; exit 1; }

tls=0 build=1 router="" mission=""
while [[ $# -gt 0 ]]; do
    case "$1" in
        --tls) tls=1 ;;
        --no-build) build=0 ;;
        --router)
            [[ $# -ge 2 ]] || usage_error "--router needs a value: zenohd or auvsim"
            router="$2"; shift
            [[ "$router" == zenohd || "$router" == auvsim ]] \
                || usage_error "--router: expected zenohd or auvsim, got '$router'" ;;
        -h|--help) sed -n '2,/^set -euo/p' "$0" | sed '$d; s/^# \{0,1\}//'; exit 0 ;;
        -*) usage_error "unknown option '$1' (see --help)" ;;
        *) [[ -z "$mission" ]] || usage_error "one MISSION only, got '$mission' and '$1'"; mission="$1" ;;
    esac
    shift
done
mission="${mission:-$DEFAULT_MISSION}"
mission="${mission#./}"
# Every service mounts the repository's mission/ at /app/mission: the mission must be in there.
[[ "$mission" == mission/* && "$mission" != *..* ]] \
    || usage_error "MISSION '$mission': give a file under mission/, relative to the repository root"
[[ -f "$ROOT/$mission" ]] || usage_error "MISSION '$mission': no such file in $ROOT"
timeout_s="${AUVSIM_CHECK_TIMEOUT:-600}"
[[ "$timeout_s" =~ ^[0-9]+$ ]] || usage_error "AUVSIM_CHECK_TIMEOUT: expected seconds, got '$timeout_s'"
[[ "${AUVSIM_UID:-0}" =~ ^[0-9]+$ ]] || usage_error "AUVSIM_UID: expected a numeric uid, got '$AUVSIM_UID'"
if ! command -v auvsim >/dev/null || ! python3 -c "import auvform" 2>/dev/null; then
    usage_error "the auvform package is not installed here: activate the project's virtual environment (pip install -e .)"
fi

# --- engine and compose ------------------------------------------------------------------------
engine="${AUVSIM_ENGINE:-}"
if [[ -z "$engine" ]]; then
    if command -v docker >/dev/null && docker info >/dev/null 2>&1; then
        engine=docker
    elif command -v podman >/dev/null; then
        engine=podman
    else
        usage_error "no container engine: neither a running Docker engine nor podman"
    fi
fi
[[ "$engine" == docker || "$engine" == podman ]] || usage_error "AUVSIM_ENGINE: expected docker or podman, got '$engine'"
command -v "$engine" >/dev/null || usage_error "AUVSIM_ENGINE=$engine: no such command"
if [[ -n "${AUVSIM_COMPOSE:-}" ]]; then
    read -r -a compose <<<"$AUVSIM_COMPOSE"
elif [[ "$engine" == docker ]] && docker compose version >/dev/null 2>&1; then
    compose=(docker compose)
elif [[ "$engine" == docker ]] && command -v docker-compose >/dev/null; then
    compose=(docker-compose)
elif [[ "$engine" == podman ]] && command -v podman-compose >/dev/null; then
    compose=(podman-compose)
else
    usage_error "no compose command for $engine (install docker compose or podman-compose, or set AUVSIM_COMPOSE)"
fi
# The compose files are merged into one before the run, by a client that merges them as the compose
# specification says: podman-compose 1.0.3 (Debian 12) appends an override's command to the base
# file's instead of replacing it. Debian's docker-compose merges without a Docker engine.
if docker compose version >/dev/null 2>&1; then
    merge=(docker compose)
elif command -v docker-compose >/dev/null; then
    merge=(docker-compose)
else
    usage_error "no docker compose or docker-compose to merge the compose files (apt-get install docker-compose: it needs no Docker engine)"
fi
say "engine $engine ($("$engine" --version 2>/dev/null | head -1)), compose: ${compose[*]}"

tag="${AUVSIM_TAG:-latest}"
image="auvform:$tag"
zenoh_version="${ZENOH_VERSION:-1.10.2}"
# Lower case and digits: a valid compose project name, unique to this check.
project="auvsimcheck$(date +%s)$$"
run_id="$project"
work="$(mktemp -d "${TMPDIR:-/tmp}/auvsim-check.XXXXXX")"
proj="$work/project"
started=0

in_userns() {
    # Files the containers' user must own: in rootless Podman that user is a subordinate uid.
    if [[ "$engine" == podman && $(id -u) -ne 0 ]]; then podman unshare "$@"; else "$@"; fi
}

cleanup() {
    local rc=$?
    set +e
    trap - EXIT INT TERM
    if [[ $started -eq 1 ]]; then
        (cd "$proj" && "${compose[@]}" -p "$project" "${files[@]}" down >>"$work/compose.log" 2>&1)
    fi
    # Whatever compose left (podman-compose does not remove the network; a container of ours that
    # compose does not know, such as the agent without a certificate).
    local ids=()
    mapfile -t ids < <("$engine" ps -a -q --filter "label=com.docker.compose.project=$project" 2>/dev/null)
    [[ ${#ids[@]} -gt 0 ]] && "$engine" rm -f "${ids[@]}" >/dev/null 2>&1
    mapfile -t ids < <("$engine" network ls -q --filter "label=com.docker.compose.project=$project" 2>/dev/null)
    [[ ${#ids[@]} -gt 0 ]] && "$engine" network rm "${ids[@]}" >/dev/null 2>&1
    if [[ -n "$("$engine" ps -a -q --filter "label=com.docker.compose.project=$project" 2>/dev/null)" ||
          -n "$("$engine" network ls -q --filter "label=com.docker.compose.project=$project" 2>/dev/null)" ]]; then
        say "warning: containers or networks of project $project are left: remove them by hand"
        rc=$(( rc == 0 ? 1 : rc ))
    fi
    in_userns rm -rf "$work"
    exit "$rc"
}
trap cleanup EXIT
trap 'exit 130' INT
trap 'exit 143' TERM

image_present() { "$engine" image inspect "$1" >/dev/null 2>&1; }
# An image that is here, or that can be pulled (Podman needs the registry: Debian's Podman has no
# unqualified-search registry).
image_available() {
    image_present "$1" && return 0
    local ref="$1" first="${1%%/*}"
    if [[ "$engine" == podman && ( "$ref" != */* || ( "$first" != *.* && "$first" != *:* && "$first" != localhost ) ) ]]; then
        [[ "$ref" == */* ]] && ref="docker.io/$ref" || ref="docker.io/library/$ref"
    fi
    "$engine" pull -q "$ref" >/dev/null 2>&1
}

debian_mirror() {
    # The first Debian archive that apt uses here (one-line and deb822 sources), else Debian's CDN.
    local f line
    for f in /etc/apt/sources.list /etc/apt/sources.list.d/*.list /etc/apt/sources.list.d/*.sources; do
        [[ -f "$f" ]] || continue
        while read -r line; do
            [[ "$line" =~ ^[[:space:]]*# ]] && continue
            if [[ "$line" =~ (https?://[^[:space:]]*/debian)/?([[:space:]]|$) ]]; then
                echo "${BASH_REMATCH[1]}"; return
            fi
        done <"$f"
    done
    echo http://deb.debian.org/debian
}

# --- the image ---------------------------------------------------------------------------------
t0=$SECONDS
if [[ $build -eq 1 ]]; then
    base="${AUVSIM_BASE_IMAGE:-}"
    dockerfile_base="$(sed -n 's/^ARG PYTHON_IMAGE=//p' "$ROOT/services/docker/Dockerfile")"
    if [[ -z "$base" ]]; then
        if image_available "$dockerfile_base"; then
            base="$dockerfile_base"
        else
            say "base image $dockerfile_base is neither here nor pullable: using one built from Debian's packages"
            base=debian
        fi
    elif [[ "$base" != debian ]]; then
        image_available "$base" || fail "AUVSIM_BASE_IMAGE=$base: no such image here, and it cannot be pulled"
    fi
    if [[ "$base" == debian ]]; then
        base="$DEBIAN_IMAGE"
        if image_present "$base"; then
            say "base image $base: present, reused (remove it to rebuild it from Debian's packages)"
        else
            command -v mmdebstrap >/dev/null \
                || usage_error "mmdebstrap is not installed (apt-get install mmdebstrap), and no base image is given (AUVSIM_BASE_IMAGE)"
            mirror="${AUVSIM_DEBIAN_MIRROR:-$(debian_mirror)}"
            say "building base image $base with mmdebstrap from $mirror"
            mmdebstrap --quiet --variant=minbase --include="$DEBIAN_PACKAGES" bookworm "$work/base.tar" "$mirror" \
                >"$work/mmdebstrap.log" 2>&1 || { tail -20 "$work/mmdebstrap.log" >&2; fail "mmdebstrap failed"; }
            "$engine" import "$work/base.tar" "$base" >"$work/import.log" 2>&1 \
                || { cat "$work/import.log" >&2; fail "$engine import of the base image failed"; }
            rm -f "$work/base.tar"
        fi
    fi
    say "base image $base ($((SECONDS - t0)) s)"

    # The machine's pip configuration, as pip sees it (files and PIP_* variables; the variables win),
    # as one file for the build, with its CA bundle passed beside it.
    mkdir -p "$work/pip"
    cert=""
    declare -A pip_conf=()
    while IFS= read -r line; do
        [[ "$line" =~ ^([^.]*)\.([^=]+)=\'(.*)\'$ ]] || continue
        origin="${BASH_REMATCH[1]}" key="${BASH_REMATCH[2]}" value="${BASH_REMATCH[3]}"
        section="$origin"
        [[ "$origin" == :env: ]] && section=global
        # Not seen by the build: a local folder of wheels (serve it as an index instead). The
        # certificate bundle is passed as a file of its own (below).
        [[ "$key" == find-links && "$value" != *://* ]] && continue
        if [[ "$key" == cert ]]; then
            [[ -z "$cert" || "$origin" == :env: ]] && cert="$value"
            continue
        fi
        [[ -n "${pip_conf[$section.$key]:-}" && "$origin" != :env: ]] && continue
        pip_conf[$section.$key]="$value"
    done < <(python3 -m pip config list 2>/dev/null || true)
    for var in REQUESTS_CA_BUNDLE SSL_CERT_FILE; do
        [[ -z "$cert" && -n "${!var:-}" ]] && cert="${!var}"
    done
    build_args=(--build-arg "PYTHON_IMAGE=$base")
    if [[ -n "$cert" ]]; then
        [[ -f "$cert" ]] || fail "pip's certificate bundle $cert does not exist"
        pip_conf[global.cert]=/run/secrets/pip-cert
        build_args+=(--secret "id=pip-cert,src=$cert")
    fi
    for section in $(printf '%s\n' "${!pip_conf[@]}" | cut -d. -f1 | sort -u); do
        echo "[$section]"
        for k in "${!pip_conf[@]}"; do
            [[ "$k" == "$section".* ]] && echo "${k#"$section".} = ${pip_conf[$k]}"
        done
    done >"$work/pip/pip.conf"
    build_args+=(--secret "id=pip.conf,src=$work/pip/pip.conf")
    uid="${AUVSIM_UID:-$(id -u)}"
    [[ "$uid" -eq 0 ]] && uid=1000  # the image's user is never root
    build_args+=(--build-arg "AUVSIM_UID=$uid")
    [[ "$engine" == podman ]] && build_args+=(--ignorefile "$ROOT/services/docker/Dockerfile.dockerignore")
    settings="$(printf '%s ' "${!pip_conf[@]}")"
    say "building $image (pip settings: ${settings:-none}; CA bundle: ${cert:-none})"
    t1=$SECONDS
    DOCKER_BUILDKIT=1 "$engine" build --network host "${build_args[@]}" -f "$ROOT/services/docker/Dockerfile" \
        -t "$image" "$ROOT" >"$work/build.log" 2>&1 || { tail -30 "$work/build.log" >&2; fail "the image build failed"; }
    say "built $image in $((SECONDS - t1)) s"
else
    image_present "$image" || usage_error "--no-build: there is no image $image"
    uid="$("$engine" run --rm --entrypoint id "$image" -u)" || fail "$image: cannot run 'id' in it"
fi

# --- the image's properties: not root, no compiler, quick to start -----------------------------
user="$("$engine" image inspect --format '{{.Config.User}}' "$image")"
[[ -n "$user" && "$user" != root && "$user" != 0 ]] || fail "$image runs as root (USER '$user')"
probe="$("$engine" run --rm --entrypoint sh "$image" -c \
    'id -u; for c in cc gcc c99 clang tcc; do command -v "$c" || true; done')" || fail "$image: cannot run sh in it"
[[ "$(head -1 <<<"$probe")" != 0 ]] || fail "$image: its processes run as uid 0"
compilers="$(tail -n +2 <<<"$probe" | tr '\n' ' ')"
[[ -z "${compilers// }" ]] || fail "$image contains a compiler: $compilers"
size="$("$engine" image inspect --format '{{.Size}}' "$image")"
t1=$SECONDS
"$engine" run --rm -v "$ROOT/mission:/app/mission:ro" "$image" validate "$mission" >"$work/validate.log" 2>&1 \
    || { cat "$work/validate.log" >&2; fail "$image: auvsim validate $mission failed in a container"; }
say "$image: user $user (uid $uid), no compiler, $((size / 1000000)) MB; a container validates the mission in $((SECONDS - t1)) s"

# --- the router -------------------------------------------------------------------------------
if [[ -z "$router" ]]; then
    if image_available "eclipse/zenoh:$zenoh_version"; then
        router=zenohd
    else
        router=auvsim
        say "eclipse/zenoh:$zenoh_version is neither here nor pullable: the router runs from $image (--router auvsim)"
    fi
elif [[ "$router" == zenohd ]]; then
    image_available "eclipse/zenoh:$zenoh_version" || fail "--router zenohd: eclipse/zenoh:$zenoh_version cannot be pulled"
fi

# --- the project: compose files for the mission, runs/, certificates ----------------------------
mkdir -p "$proj/services/deploy/zenoh" "$proj/runs"
ln -s "$ROOT/mission" "$proj/mission"
cp "$ROOT"/services/deploy/zenoh/client*.json5 "$proj/services/deploy/zenoh/"
(cd "$ROOT" && python3 services/deploy/compose_for.py "$mission" --out "$proj/docker-compose.yml" \
    --tls-out "$proj/services/deploy/docker-compose.tls.yml" \
    --acl-out "$proj/services/deploy/zenoh/router-tls-acl.json5" \
    --router-out "$proj/services/deploy/docker-compose.router.yml" \
    --router-tls-out "$proj/services/deploy/docker-compose.router-tls.yml") \
    || fail "services/deploy/compose_for.py $mission failed"
if [[ "$mission" == "$DEFAULT_MISSION" ]]; then
    # The shipped files are this mission's: run them, and say so when they are stale.
    for f in docker-compose.yml services/deploy/docker-compose.tls.yml services/deploy/zenoh/router-tls-acl.json5 \
             services/deploy/docker-compose.router.yml services/deploy/docker-compose.router-tls.yml; do
        cmp -s "$ROOT/$f" "$proj/$f" || fail "$f is not what compose_for.py makes of $mission: regenerate it (see its first lines)"
    done
fi
files=(-f docker-compose.yml)
if [[ $tls -eq 1 ]]; then
    files+=(-f services/deploy/docker-compose.tls.yml)
    [[ "$router" == auvsim ]] && files+=(-f services/deploy/docker-compose.router-tls.yml)
    read -r -a ids < <(python3 -c "import sys; from pathlib import Path; from auvform.config.loader import load_mission
print(*load_mission(Path(sys.argv[1])).ids)" "$ROOT/$mission")
    bash "$ROOT/services/deploy/gen_certs.sh" "$proj/services/deploy/certs" router mission recorder "${ids[@]}" \
        >"$work/certs.log" 2>&1 || { cat "$work/certs.log" >&2; fail "gen_certs.sh failed"; }
    # The image's user owns every key (the folder is private to us).
    in_userns chown -R "$uid" "$proj/services/deploy/certs"
else
    [[ "$router" == auvsim ]] && files+=(-f services/deploy/docker-compose.router.yml)
fi
in_userns chown "$uid" "$proj/runs"
export RUN_ID="$run_id" MISSION="$mission" AUVSIM_MODE=lockstep AUVSIM_RTF=1 AUVSIM_TAG="$tag" \
    ZENOH_VERSION="$zenoh_version"
say "compose files: ${files[*]}"
(cd "$proj" && "${merge[@]}" "${files[@]}" config >"$proj/merged.yml" 2>"$work/config.log") \
    || { cat "$work/config.log" >&2; fail "${merge[*]} config rejects the compose files"; }
# The TLS override publishes the router's port for vehicles on other hosts; the check needs no such
# port, and the host's 7447 may be another Zenoh user's.
python3 - "$proj/merged.yml" <<'EOF' || fail "cannot read the merged compose file"
import sys
import yaml

path = sys.argv[1]
with open(path) as f:
    doc = yaml.safe_load(f)
doc["services"]["router"].pop("ports", None)
with open(path, "w") as f:
    yaml.safe_dump(doc, f, sort_keys=False)
EOF
files=(-f merged.yml)

# --- the run ----------------------------------------------------------------------------------
service_ids() {
    "$engine" ps -a -q --filter "label=com.docker.compose.project=$project" \
        --filter "label=com.docker.compose.service=$1"
}
say "up: ${compose[*]} (run $run_id, router: $router$([[ $tls -eq 1 ]] && echo ', mutual TLS'))"
t1=$SECONDS
started=1
(cd "$proj" && "${compose[@]}" -p "$project" "${files[@]}" up -d --no-build >"$work/compose.log" 2>&1) \
    || { tail -30 "$work/compose.log" >&2; fail "compose up failed"; }
declare -A cid=()
for service in $(python3 -c "import yaml, sys; print(*yaml.safe_load(open(sys.argv[1]))['services'])" \
                 "$proj/docker-compose.yml"); do
    cid[$service]="$(service_ids "$service")"
    [[ -n "${cid[$service]}" ]] || { tail -30 "$work/compose.log" >&2; fail "compose up started no $service container"; }
done
state() { "$engine" inspect --format '{{.State.Status}} {{.State.ExitCode}}' "$1"; }
show_logs() {
    say "--- last lines of $1:"
    "$engine" logs --tail 15 "${cid[$1]}" 2>&1 | sed 's/^/    /' >&2 || true
}
# The recorder ends last, once it has every agent's last data; a service that fails makes the
# others wait for it (the recorder, for ever), so the check stops at the first failure.
say "waiting for the recorder (at most $timeout_s s)"
deadline=$((SECONDS + timeout_s))
failed=()
while [[ "$(state "${cid[recorder]}")" != exited* ]]; do
    for service in "${!cid[@]}"; do
        [[ "$service" == router ]] && continue
        read -r status code < <(state "${cid[$service]}")
        [[ "$status" == exited && "$code" != 0 ]] && failed+=("$service (exit $code)")
    done
    [[ ${#failed[@]} -gt 0 ]] && break
    if [[ $SECONDS -ge $deadline ]]; then
        show_logs recorder
        fail "the recorder did not finish within $timeout_s s"
    fi
    sleep 2
done
run_s=$((SECONDS - t1))
if [[ ${#failed[@]} -eq 0 ]]; then
    for service in "${!cid[@]}"; do
        [[ "$service" == router ]] && continue
        read -r status code < <(state "${cid[$service]}")
        # Every other process has ended before the recorder writes its last record.
        [[ "$status" == exited && "$code" == 0 ]] || failed+=("$service ($status, exit $code)")
    done
fi
if [[ ${#failed[@]} -gt 0 ]]; then
    for service in "${!cid[@]}"; do show_logs "$service"; done
    fail "services failed after $run_s s: ${failed[*]}"
fi
say "every service exited 0; the run took $run_s s from compose up"

if [[ $tls -eq 1 ]]; then
    # An agent with the run's CA (it can check the router) but no certificate of its own: the router
    # requires one, so the session cannot open within its connect timeout.
    router_id="${cid[router]}"
    network="$("$engine" inspect --format '{{range $k, $v := .NetworkSettings.Networks}}{{$k}} {{end}}' "$router_id" | awk '{print $1}')"
    mkdir -p "$work/nocert"
    cp "$proj/services/deploy/certs/router/ca.pem" "$work/nocert/ca.pem"
    cat >"$work/nocert/client.json5" <<'EOF'
{
  connect: { timeout_ms: 10000 },
  transport: { link: { protocols: ["tls"], tls: { root_ca_certificate: "/nocert/ca.pem", verify_name_on_connect: true } } },
}
EOF
    chmod -R a+rX "$work/nocert"
    set +e
    timeout --foreground 90 "$engine" run --rm --label "com.docker.compose.project=$project" --network "$network" \
        -v "$work/nocert:/nocert:ro" "$image" agent --mission "$mission" --run-id "$run_id" \
        --connect tls/router:7447 --zenoh-config /nocert/client.json5 --id "${ids[0]}" >"$work/nocert.log" 2>&1
    code=$?
    set -e
    if [[ $code -eq 0 ]]; then
        cat "$work/nocert.log" >&2
        fail "an agent without a certificate ran against the TLS router"
    fi
    # Refused by the router, not stopped by anything else (a bad configuration, a missing file).
    refusal="$(grep -m1 "cannot open a Zenoh client session on tls/router:7447" "$work/nocert.log" || true)"
    [[ -n "$refusal" ]] || { cat "$work/nocert.log" >&2; fail "the agent without a certificate failed, but not to connect"; }
    [[ "$("$engine" inspect --format '{{.State.Running}}' "$router_id")" == true ]] \
        || fail "the router is not running: the agent without a certificate proves nothing"
    say "an agent container without a certificate is refused (exit $code: ${refusal:0:120})"
fi
(cd "$proj" && "${compose[@]}" -p "$project" "${files[@]}" down >>"$work/compose.log" 2>&1) || say "warning: compose down failed"
started=0

# --- the comparison -----------------------------------------------------------------------------
log="$proj/runs/$run_id.mcap"
[[ -s "$log" ]] || fail "the recorder wrote no log $log"
t1=$SECONDS
auvsim analyze --json "$log" >"$work/compose.json" 2>"$work/analyze.log" \
    || { cat "$work/analyze.log" >&2; fail "auvsim analyze of the compose run's log failed"; }
(cd "$ROOT" && auvsim run "$mission" --transport inproc --quiet --set timing.mode=lockstep --set timing.rtf=1 \
    --out "$work/inproc" >"$work/inproc.log" 2>&1) || { tail -20 "$work/inproc.log" >&2; fail "the in-process run failed"; }
auvsim analyze --json "$work/inproc/run.mcap" >"$work/inproc.json" 2>"$work/analyze.log" \
    || { cat "$work/analyze.log" >&2; fail "auvsim analyze of the in-process run failed"; }
python3 - "$work/compose.json" "$work/inproc.json" <<'EOF' || fail "the compose run's metrics differ from the in-process run's"
import json
import sys


def leaves(node, path=""):
    """Every scalar of the analysis, by path."""
    if isinstance(node, dict):
        return {k: v for key, value in node.items() for k, v in leaves(value, f"{path}/{key}").items()}
    if isinstance(node, list):
        return {k: v for i, value in enumerate(node) for k, v in leaves(value, f"{path}/{i}").items()}
    return {path: node}


compose, inproc = (leaves(json.load(open(p))) for p in sys.argv[1:3])
compose.pop("/file", None), inproc.pop("/file", None)  # where each log is
diff = sorted(k for k in compose.keys() | inproc.keys() if compose.get(k, "absent") != inproc.get(k, "absent"))
for key in diff[:10]:
    print(f"check_compose: {key}: compose {compose.get(key, 'absent')!r}, in-process {inproc.get(key, 'absent')!r}",
          file=sys.stderr)
if diff:
    print(f"check_compose: {len(diff)} of {len(compose)} values differ", file=sys.stderr)
    sys.exit(1)
print(f"check_compose: all {len(compose)} values of auvsim analyze --json are equal", file=sys.stderr)
EOF
say "PASS: $mission through compose ($([[ $tls -eq 1 ]] && echo 'mutual TLS, ')router $router) gives the in-process run's metrics (reference and comparison $((SECONDS - t1)) s; total $((SECONDS - t0)) s)"
