"""Write the docker compose files of a mission: a router, the mission service, the recorder, one
service per vehicle.

    python services/deploy/compose_for.py MISSION [--out FILE] [--tls-out FILE] [--acl-out FILE]
        [--router-out FILE] [--router-tls-out FILE]

`--out` (default: stdout) gets the compose file of a plain run: every service talks TCP to the
`eclipse/zenoh` router on the compose network. `--tls-out` gets an override file that switches the
same services to mutual TLS with one certificate per service, against a router that enforces the
access control written by `--acl-out` (only the mission service publishes formation commands and
time grants; each agent publishes only under its own id). `--router-out` and `--router-tls-out` get
overrides that run the router from the auvsim image (`auvsim router`) instead of `eclipse/zenoh`, for
a site that cannot pull that image or wants a single one; the TLS one goes after the TLS override.
The shipped top-level docker-compose.yml and the files of services/deploy (docker-compose.tls.yml,
docker-compose.router.yml, docker-compose.router-tls.yml, zenoh/router-tls-acl.json5) are this
script's output for mission/formation_change_acoustic.yaml (tests/deploy/test_compose.py checks it).

Run it from the repository root: MISSION is relative to it, as it is to /app in the image, and
docker compose resolves the output's relative paths against the first compose file's folder.
"""

from __future__ import annotations

import argparse
import json
import sys
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import yaml

from auvform.config.loader import load_mission
from auvform.transport.keys import DEFAULT_PREFIX, RunKeys, check_segment

IMAGE = "auvform:${AUVSIM_TAG:-latest}"
ZENOH_IMAGE = "eclipse/zenoh:${ZENOH_VERSION:-1.10.2}"
DOCKERFILE = "services/docker/Dockerfile"
ROUTER_PORT = 7447
# Where the Dockerfile puts the Zenoh configurations, and where each service finds its certificate.
CONFIG_DIR = "/app/deploy/zenoh"
CERTS_DIR = "/certs"
HOST_CERTS = "./services/deploy/certs"
# Read-only: the services read missions and FMUs; they write only the recorder's runs/.
MISSION_MOUNT = "./mission:/app/mission:ro"
# Interpolated by docker compose from the environment (or .env): one run id and timing for everyone.
RUN_ID = "${RUN_ID:-compose-run}"
TIMING = ["--set", "timing.mode=${AUVSIM_MODE:-lockstep}", "--set", "timing.rtf=${AUVSIM_RTF:-1}"]
OUTPUTS = ("--out docker-compose.yml --tls-out services/deploy/docker-compose.tls.yml "
           "--acl-out services/deploy/zenoh/router-tls-acl.json5 "
           "--router-out services/deploy/docker-compose.router.yml "
           "--router-tls-out services/deploy/docker-compose.router-tls.yml")

Doc = dict[str, Any]


def _commands(vehicle_ids: Sequence[str], mission_path: str, prefix: str, connect: str,
              config: str) -> dict[str, list[str]]:
    """The `auvsim` command of every service but the router (the image's entry point is `auvsim`)."""
    common = ["--mission", f"${{MISSION:-{mission_path}}}", "--run-id", RUN_ID,
              *([] if prefix == DEFAULT_PREFIX else ["--prefix", prefix]),
              "--connect", connect, "--zenoh-config", f"{CONFIG_DIR}/{config}", *TIMING]
    commands = {"recorder": ["recorder", *common, "--out", f"/runs/{RUN_ID}.mcap"]}
    for vid in vehicle_ids:
        commands[vid] = ["agent", *common, "--id", vid]
    commands["mission"] = ["mission", *common]
    return commands


def plain_compose(vehicle_ids: Sequence[str], mission_path: str, prefix: str = DEFAULT_PREFIX) -> Doc:
    """The compose file of a plain run (TCP, no authentication); `mission_path` is inside the image."""
    services: Doc = {
        "router": {
            "image": ZENOH_IMAGE,
            # zenohd's own arguments: an explicit endpoint, and no multicast (the compose network
            # does not need it, and it would answer other Zenoh users' scouting).
            "command": ["--listen", f"tcp/0.0.0.0:{ROUTER_PORT}", "--no-multicast-scouting"],
        },
    }
    connect = f"tcp/router:{ROUTER_PORT}"
    for name, command in _commands(vehicle_ids, mission_path, prefix, connect, "client.json5").items():
        service: Doc = {"image": IMAGE, "build": {"context": ".", "dockerfile": DOCKERFILE},
                        "command": command, "depends_on": ["router"]}
        # The mission folder is mounted: a mission and the vehicle FMUs it names beside it are seen by
        # every service (each loads the mission and checks its FMUs) without rebuilding the image.
        service["volumes"] = [MISSION_MOUNT]
        if name == "recorder":
            service["volumes"] = ["./runs:/runs", MISSION_MOUNT]
        services[name] = service
    return {"services": services}


def tls_override(vehicle_ids: Sequence[str], mission_path: str, prefix: str = DEFAULT_PREFIX) -> Doc:
    """An override of `plain_compose`: mutual TLS, and a router enforcing the access control."""
    services: Doc = {
        "router": {
            "command": ["--config", f"{CONFIG_DIR}/router-tls-acl.json5", "--listen",
                        f"tls/0.0.0.0:{ROUTER_PORT}", "--no-multicast-scouting"],
            "volumes": [f"{HOST_CERTS}/router:{CERTS_DIR}:ro", f"./services/deploy/zenoh:{CONFIG_DIR}:ro"],
            # Authenticated and access-controlled: vehicles on other hosts may join (see the README).
            "ports": [f"{ROUTER_PORT}:{ROUTER_PORT}"],
        },
    }
    connect = f"tls/router:{ROUTER_PORT}"
    for name, command in _commands(vehicle_ids, mission_path, prefix, connect, "client-tls.json5").items():
        # Each service mounts only its own certificate and key (volumes add to the base file's).
        services[name] = {"command": command, "volumes": [f"{HOST_CERTS}/{name}:{CERTS_DIR}:ro"]}
    return {"services": services}


def router_override(*, tls: bool = False) -> Doc:
    """An override of the router service: `auvsim router` from the auvsim image instead of zenohd,
    listening where the base file's (or, with `tls`, the TLS override's) router does. The TLS router
    reads the same configuration and certificates as zenohd would, from the TLS override's mounts."""
    if tls:
        command = ["router", "--zenoh-config", f"{CONFIG_DIR}/router-tls-acl.json5",
                   "--listen", f"tls/0.0.0.0:{ROUTER_PORT}"]
    else:
        command = ["router", "--listen", f"tcp/0.0.0.0:{ROUTER_PORT}"]
    return {"services": {"router": {"image": IMAGE, "command": command}}}


def _allow(rule_id: str, messages: list[str], key_exprs: list[str], flow: str = "ingress") -> Doc:
    return {"id": rule_id, "permission": "allow", "flows": [flow], "messages": messages,
            "key_exprs": key_exprs}


def router_acl(vehicle_ids: Sequence[str], prefix: str = DEFAULT_PREFIX) -> Doc:
    """Zenoh access control for a run's router: deny by default, then what each certificate may do.

    Subjects are certificates' common names (gen_certs.sh names them after the services). Every
    authenticated service may subscribe to the run and receive what is routed to it; publications
    and liveliness tokens are allowed only on the keys that service owns (auvform.transport.keys).
    `*` stands for the run id, so one configuration serves every run.
    """
    keys = RunKeys(prefix, "RUN")
    run = keys.root.replace("/RUN", "/*")

    def k(key: str) -> str:
        return key.replace(keys.root, run)

    # Subscriptions travel both ways: in from a subscriber, and out to the publishers, which send
    # only what some subscriber wants (a declared publisher that knows of none stays silent).
    subscribe = ["declare_subscriber", "declare_liveliness_subscriber", "liveliness_query"]
    # What is lost while the router restarts is asked for again: from the caches of Zenoh's advanced
    # publishers (telemetry, formation commands, events), whose heartbeats and queryables live under
    # `<key>/@adv/pub/...` (a `**` does not match an `@` chunk), and from the agents' frame replay.
    # (A cache answers with the samples' own keys.)
    def adv(key: str) -> list[str]:
        return [f"{k(key)}/@adv/pub/**", k(key)]

    recovery = [f"{run}/**/@adv/pub/**", k(keys.medium_replay("*"))]
    rules = [
        _allow("subscribe", [*subscribe, "query"], [f"{run}/**", *recovery]),
        _allow("deliver", ["put", "liveliness_token", "reply", "query", "declare_queryable", *subscribe],
               [f"{run}/**", *recovery], flow="egress"),
        _allow("mission-publishes", ["put"], [k(keys.formation_all()), k(keys.grant()), k(keys.start()),
                                              k(keys.events())]),
        _allow("mission-recovery", ["put", "declare_queryable", "reply"],
               [*adv(keys.formation_all()), *adv(keys.events())]),
        _allow("mission-alive", ["liveliness_token"], [k(keys.alive("mission", "mission"))]),
        _allow("recorder-alive", ["liveliness_token"], [k(keys.alive("recorder", "recorder"))]),
    ]
    subjects: list[Doc] = [{"id": "any-service"},
                           {"id": "mission", "cert_common_names": ["mission"]},
                           {"id": "recorder", "cert_common_names": ["recorder"]}]
    policies = [{"rules": ["subscribe", "deliver"], "subjects": ["any-service"]},
                {"rules": ["mission-publishes", "mission-recovery", "mission-alive"],
                 "subjects": ["mission"]},
                {"rules": ["recorder-alive"], "subjects": ["recorder"]}]
    for vid in vehicle_ids:
        check_segment(vid, "vehicle id")
        rules.append(_allow(f"agent-{vid}", ["put"], [k(keys.medium(vid)), k(keys.telemetry(vid)),
                                                      k(keys.report(vid)), k(keys.final(vid))]))
        rules.append(_allow(f"agent-{vid}-recovery", ["put", "declare_queryable", "reply"],
                            [*adv(keys.telemetry(vid)), k(keys.medium_replay(vid))]))
        rules.append(_allow(f"agent-{vid}-alive", ["liveliness_token"], [k(keys.alive("agent", vid))]))
        subjects.append({"id": f"agent-{vid}", "cert_common_names": [vid]})
        policies.append({"rules": [f"agent-{vid}", f"agent-{vid}-recovery", f"agent-{vid}-alive"],
                         "subjects": [f"agent-{vid}"]})
    return {"enabled": True, "default_permission": "deny", "rules": rules, "subjects": subjects,
            "policies": policies}


def router_tls_config(vehicle_ids: Sequence[str], prefix: str = DEFAULT_PREFIX) -> Doc:
    """The router's Zenoh configuration: TLS only, client certificates required, access control."""
    tls = {"root_ca_certificate": f"{CERTS_DIR}/ca.pem", "listen_certificate": f"{CERTS_DIR}/cert.pem",
           "listen_private_key": f"{CERTS_DIR}/key.pem", "enable_mtls": True}
    return {
        "mode": "router",
        "listen": {"endpoints": [f"tls/0.0.0.0:{ROUTER_PORT}"]},
        "scouting": {"multicast": {"enabled": False}, "gossip": {"enabled": False}},
        "transport": {"link": {"protocols": ["tls"], "tls": tls}},
        "access_control": router_acl(vehicle_ids, prefix),
    }


def _comment(lines: Sequence[str], marker: str) -> str:
    return "".join(f"{marker} {line}".rstrip() + "\n" for line in lines)


def _yaml(doc: Doc) -> str:
    # Flow style for the leaves keeps each command on a line or two.
    return yaml.safe_dump(doc, sort_keys=False, width=200, default_flow_style=None)


def render(mission_file: str, *, prefix: str = DEFAULT_PREFIX) -> dict[str, str]:
    """The generated files for `mission_file` (relative to the repository root, which is also where
    it lives in the image): "compose", "tls" (the override), "acl" (the router's configuration), and
    the overrides that run the router from the auvsim image, "router" (plain) and "router-tls"."""
    ids = list(load_mission(Path(mission_file)).ids)
    prefix_arg = "" if prefix == DEFAULT_PREFIX else f" --prefix {prefix}"
    generated = [f"Generated by services/deploy/compose_for.py from {mission_file}: edit that script, or",
                 f"regenerate: python services/deploy/compose_for.py {mission_file}{prefix_arg} {OUTPUTS}"]
    names = " ".join(["router", "mission", "recorder", *ids])
    tls_usage = ["", "Mutual TLS and access control on top of docker-compose.yml (certificates first):",
                 f"  services/deploy/gen_certs.sh services/deploy/certs {names}",
                 "  docker compose -f docker-compose.yml -f services/deploy/docker-compose.tls.yml up"]
    router_usage = ["", "The router from the auvsim image (`auvsim router`) instead of eclipse/zenoh:",
                    "  docker compose -f docker-compose.yml -f services/deploy/docker-compose.router.yml up"]
    router_tls_usage = ["", "The router from the auvsim image, with mutual TLS and access control",
                        "(this file goes after the TLS override):",
                        "  docker compose -f docker-compose.yml -f services/deploy/docker-compose.tls.yml \\",
                        "    -f services/deploy/docker-compose.router-tls.yml up"]
    acl_usage = ["", "The router's configuration in docker-compose.tls.yml: TLS only, client certificates",
                 "required, access control by certificate common name (paths are inside the container)."]
    return {
        "compose": _comment(generated, "#") + _yaml(plain_compose(ids, mission_file, prefix)),
        "tls": _comment(generated + tls_usage, "#") + _yaml(tls_override(ids, mission_file, prefix)),
        "acl": _comment(generated + acl_usage, "//") + json.dumps(router_tls_config(ids, prefix), indent=2)
        + "\n",
        "router": _comment(generated + router_usage, "#") + _yaml(router_override()),
        "router-tls": _comment(generated + router_tls_usage, "#") + _yaml(router_override(tls=True)),
    }


def main(argv: Sequence[str] | None = None) -> int:
    """Write the files asked for (the compose file to stdout without --out)."""
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("mission", help="mission file, relative to the repository root (as in the image)")
    p.add_argument("--out", type=Path, default=None, help="compose file to write (default: stdout)")
    p.add_argument("--tls-out", type=Path, default=None, help="TLS override file to write")
    p.add_argument("--acl-out", type=Path, default=None, help="router configuration (TLS, access control)")
    p.add_argument("--router-out", type=Path, default=None,
                   help="override file: the router from the auvsim image (plain TCP)")
    p.add_argument("--router-tls-out", type=Path, default=None,
                   help="override file: the router from the auvsim image (after the TLS override)")
    p.add_argument("--prefix", default=DEFAULT_PREFIX,
                   help=f"Zenoh key prefix of the runs (default: {DEFAULT_PREFIX})")
    args = p.parse_args(argv)
    files = render(args.mission, prefix=args.prefix)
    if args.out is None:
        sys.stdout.write(files["compose"])
    else:
        args.out.write_text(files["compose"])
    for key, path in (("tls", args.tls_out), ("acl", args.acl_out), ("router", args.router_out),
                      ("router-tls", args.router_tls_out)):
        if path is not None:
            path.write_text(files[key])
    return 0


if __name__ == "__main__":
    sys.exit(main())
