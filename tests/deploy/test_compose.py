"""The docker compose files: `docker-compose config` accepts them, every command is a real `auvsim`
invocation, and they are what services/deploy/compose_for.py makes of the mission.

No Docker engine is needed: `docker-compose config` only reads, interpolates and validates.
"""

from __future__ import annotations

import importlib.util
import os
import re
import shutil
import subprocess
from pathlib import Path
from types import ModuleType
from typing import Any

import pytest
import yaml
import zenoh

from auvform.cli import build_parser
from auvform.config.loader import load_mission

ROOT = Path(__file__).resolve().parents[2]
COMPOSE = ROOT / "docker-compose.yml"
TLS = ROOT / "services" / "deploy" / "docker-compose.tls.yml"
ACL = ROOT / "services" / "deploy" / "zenoh" / "router-tls-acl.json5"
ROUTER = ROOT / "services" / "deploy" / "docker-compose.router.yml"
ROUTER_TLS = ROOT / "services" / "deploy" / "docker-compose.router-tls.yml"
CHECK = ROOT / "services" / "deploy" / "check_compose.sh"
DOCKERFILE = ROOT / "services" / "docker" / "Dockerfile"
SHIPPED_MISSION = "mission/formation_change_acoustic.yaml"
# zenohd's options that the compose files use (zenohd/src/main.rs of Zenoh 1.x).
ZENOHD_FLAGS = {"--config", "--listen", "--no-multicast-scouting"}


def _compose_for() -> ModuleType:
    path = ROOT / "services" / "deploy" / "compose_for.py"
    spec = importlib.util.spec_from_file_location("compose_for", path)
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def _config(tmp_path: Path, *files: Path, env: dict[str, str] | None = None) -> dict[str, Any]:
    """`docker-compose config` of `files` (resolved: interpolated, merged), with only `env` set."""
    exe = shutil.which("docker-compose")
    assert exe is not None, "docker-compose is not installed (.ci/run installs Debian's package)"
    env_file = tmp_path / "empty.env"
    env_file.write_text("")  # a developer's own .env must not change what is tested
    argv = [exe, "--env-file", str(env_file), "--project-directory", str(ROOT)]
    for f in files:
        argv += ["-f", str(f)]
    keep = {k: v for k, v in os.environ.items() if k in ("PATH", "HOME")}
    res = subprocess.run([*argv, "config"], capture_output=True, text=True, timeout=60,
                         env={**keep, **(env or {})}, cwd=tmp_path)
    assert res.returncode == 0, res.stderr
    return yaml.safe_load(res.stdout)


def _image_path(path: str) -> Path:
    """Where a path inside the image comes from in the repository (see the Dockerfile's COPY lines)."""
    if path.startswith("/app/deploy/zenoh/"):
        return ROOT / "services" / "deploy" / "zenoh" / path.removeprefix("/app/deploy/zenoh/")
    assert not path.startswith("/"), f"{path}: not a path the image provides"
    return ROOT / path  # relative to the image's working directory /app, which mirrors the repository


def _auvsim_services(config: dict[str, Any]) -> dict[str, Any]:
    """The parsed `auvsim` command line of every service but the zenohd router."""
    parser = build_parser()
    return {name: parser.parse_args(service["command"]) for name, service in config["services"].items()
            if name != "router"}


def _check_run(config: dict[str, Any], mission_ids: list[str], protocol: str, zenoh_config: str) -> None:
    services = _auvsim_services(config)
    verbs = {name: args.verb for name, args in services.items()}
    assert verbs == {"recorder": "recorder", "mission": "mission", **{v: "agent" for v in mission_ids}}
    assert {args.vehicle_id: name for name, args in services.items() if args.verb == "agent"} == {
        v: v for v in mission_ids}
    assert len({args.run_id for args in services.values()}) == 1
    assert len({str(args.mission) for args in services.values()}) == 1
    assert len({tuple(args.overrides) for args in services.values()}) == 1
    for args in services.values():
        assert args.connect == [f"{protocol}/router:7447"]
        assert str(args.zenoh_config) == f"/app/deploy/zenoh/{zenoh_config}"
        assert _image_path(str(args.zenoh_config)).is_file()
        assert not args.realtime  # the timing comes from the mission overrides, the same for everyone
    mission_file = _image_path(str(services["mission"].mission))
    assert list(load_mission(mission_file, services["mission"].overrides).ids) == mission_ids
    recorder = services["recorder"]
    assert str(recorder.out).startswith("/runs/")
    assert f"{ROOT}/runs:/runs:rw" in config["services"]["recorder"]["volumes"]
    router = config["services"]["router"]
    assert router["image"].startswith("eclipse/zenoh:")
    flags = {a for a in router["command"] if a.startswith("-")}
    assert "--no-multicast-scouting" in flags and flags <= ZENOHD_FLAGS
    listen = router["command"][router["command"].index("--listen") + 1]
    assert listen == f"{protocol}/0.0.0.0:7447"


def test_docker_compose_accepts_the_file_and_every_command_is_a_real_auvsim_call(tmp_path: Path) -> None:
    config = _config(tmp_path, COMPOSE)
    ids = list(load_mission(ROOT / SHIPPED_MISSION).ids)
    _check_run(config, ids, "tcp", "client.json5")
    images = {s["image"] for name, s in config["services"].items() if name != "router"}
    assert images == {"auvform:latest"}  # one image for every auvsim service
    for name, service in config["services"].items():
        if name != "router":
            assert service["build"]["dockerfile"] == "services/docker/Dockerfile"
            assert Path(service["build"]["context"]) == ROOT
    # Lockstep by default: the mission as the services load it.
    args = _auvsim_services(config)["mission"]
    assert load_mission(ROOT / SHIPPED_MISSION, args.overrides).timing.mode == "lockstep"


def test_realtime_is_chosen_by_the_environment_for_every_service(tmp_path: Path) -> None:
    config = _config(tmp_path, COMPOSE, env={"AUVSIM_MODE": "realtime", "AUVSIM_RTF": "4", "RUN_ID": "r-42"})
    for args in _auvsim_services(config).values():
        timing = load_mission(ROOT / SHIPPED_MISSION, args.overrides).timing
        assert (timing.mode, timing.rtf) == ("realtime", 4.0)
        assert args.run_id == "r-42"
    assert str(_auvsim_services(config)["recorder"].out) == "/runs/r-42.mcap"


def test_the_tls_override_gives_each_service_its_own_certificate(tmp_path: Path) -> None:
    config = _config(tmp_path, COMPOSE, TLS)
    ids = list(load_mission(ROOT / SHIPPED_MISSION).ids)
    _check_run(config, ids, "tls", "client-tls.json5")
    for name, service in config["services"].items():
        mounts = [v for v in service["volumes"] if ":/certs" in v]
        assert mounts == [f"{ROOT}/services/deploy/certs/{name}:/certs:ro"]
    router = config["services"]["router"]
    config_file = router["command"][router["command"].index("--config") + 1]
    assert _image_path(config_file) == ACL
    for path in ACL.parent.glob("*.json5"):
        zenoh.Config.from_file(str(path))  # valid Zenoh configurations


def test_the_shipped_files_are_what_compose_for_makes_of_the_mission() -> None:
    files = _compose_for().render(SHIPPED_MISSION)
    assert files["compose"] == COMPOSE.read_text()
    assert files["tls"] == TLS.read_text()
    assert files["acl"] == ACL.read_text()
    assert files["router"] == ROUTER.read_text()
    assert files["router-tls"] == ROUTER_TLS.read_text()


def test_compose_for_writes_one_service_per_vehicle_of_a_bigger_fleet(tmp_path: Path) -> None:
    mission = yaml.safe_load((ROOT / SHIPPED_MISSION).read_text())
    template = mission["vehicles"][2]
    for i in (4, 5):
        initial = {**template["initial"], "y": -8 * i}
        mission["vehicles"].append({**template, "id": f"f{i}", "initial": initial})
    path = tmp_path / "six.yaml"
    path.write_text(yaml.safe_dump(mission))
    files = _compose_for().render(str(path))
    compose, tls = tmp_path / "docker-compose.yml", tmp_path / "docker-compose.tls.yml"
    compose.write_text(files["compose"])
    tls.write_text(files["tls"])
    config = _config(tmp_path, compose, tls)
    ids = ["leader", "f1", "f2", "f3", "f4", "f5"]
    assert set(config["services"]) == {"router", "recorder", "mission", *ids}
    assert {a.vehicle_id for a in _auvsim_services(config).values() if a.verb == "agent"} == set(ids)
    # The router's access control names every vehicle, each allowed only its own keys.
    acl = files["acl"]
    for vid in ids:
        assert f'"cert_common_names": [\n          "{vid}"\n        ]' in acl
        assert f'"auvsim/*/medium/{vid}"' in acl and f'"auvsim/*/clock/report/{vid}"' in acl
        assert f'"auvsim/*/clock/final/{vid}"' in acl


def test_the_dockerfile_builds_the_fmus_into_the_cache_and_copies_what_compose_uses() -> None:
    text = DOCKERFILE.read_text()
    assert re.search(r"AUVFORM_CACHE_DIR=/opt/auvform/fmus", text)
    assert "RUN auvsim build-fmus" in text
    # Both stages share the cache location, so the final image finds the FMUs it was built with.
    assert text.count("AUVFORM_CACHE_DIR=/opt/auvform/fmus") == 2
    copies = [line.split()[1:-1] for line in text.splitlines()
              if line.startswith("COPY ") and "--from" not in line]
    assert len(copies) == 5
    for sources in copies:
        for source in sources:
            assert (ROOT / source).exists(), f"COPY {source}: no such file in the repository"
    assert "COPY mission ./mission" in text and "COPY services/deploy/zenoh ./deploy/zenoh" in text
    assert "WORKDIR /app" in text and 'ENTRYPOINT ["auvsim"]' in text
    ignore = (DOCKERFILE.parent / "Dockerfile.dockerignore").read_text().split()
    assert "**/certs/" in ignore and "**/*.pem" in ignore  # private keys never enter the image


@pytest.mark.parametrize("name", ["client.json5", "client-tls.json5"])
def test_the_client_configurations_wait_for_the_router_and_reconnect_quickly(name: str) -> None:
    conf = zenoh.Config.from_file(str(ACL.parent / name))
    assert conf.get_json("connect/timeout_ms") == "60000"
    assert '"period_init_ms":250' in conf.get_json("connect/retry")


def test_every_auvsim_service_mounts_the_mission_folder_read_only(tmp_path: Path) -> None:
    # FMUs never enter the image (Dockerfile.dockerignore): a mission's own vehicle FMU reaches every
    # service, each of which loads the mission and checks its FMUs, through this mount.
    config = _config(tmp_path, COMPOSE)
    for name, service in config["services"].items():
        if name == "router":
            continue
        mounts = [v.rsplit(":", 2) if isinstance(v, str) else [v["source"], v["target"], v.get("read_only")]
                  for v in service["volumes"]]
        assert [str(ROOT / "mission"), "/app/mission", "ro"] in mounts or \
            [str(ROOT / "mission"), "/app/mission", True] in mounts, (name, mounts)


def _router_args(config: dict[str, Any]) -> Any:
    router = config["services"]["router"]
    assert router["image"] == "auvform:latest"  # the image of every other service
    args = build_parser().parse_args(router["command"])
    assert args.verb == "router"
    return args


def test_the_router_override_runs_auvsim_router_from_the_auvsim_image(tmp_path: Path) -> None:
    config = _config(tmp_path, COMPOSE, ROUTER)
    args = _router_args(config)
    assert args.listen == ["tcp/0.0.0.0:7447"] and args.zenoh_config is None
    # Everything else is the base file's run.
    ids = list(load_mission(ROOT / SHIPPED_MISSION).ids)
    assert {a.connect[0] for a in _auvsim_services(config).values()} == {"tcp/router:7447"}
    assert set(config["services"]) == {"router", "recorder", "mission", *ids}


def test_the_tls_router_override_reads_the_access_control_and_the_routers_certificate(tmp_path: Path) -> None:
    config = _config(tmp_path, COMPOSE, TLS, ROUTER_TLS)
    args = _router_args(config)
    assert args.listen == ["tls/0.0.0.0:7447"]
    assert _image_path(str(args.zenoh_config)) == ACL
    router = config["services"]["router"]
    assert f"{ROOT}/services/deploy/certs/router:/certs:ro" in router["volumes"]
    conf = zenoh.Config.from_file(str(ACL))
    assert conf.get_json("transport/link/tls/listen_private_key") == '"/certs/key.pem"'
    assert conf.get_json("access_control/default_permission") == '"deny"'
    # The clients are the TLS override's, unchanged by the router's.
    services = _auvsim_services(config)
    assert {a.connect[0] for a in services.values()} == {"tls/router:7447"}


def test_the_dockerfile_reads_pip_settings_only_as_build_secrets() -> None:
    text = DOCKERFILE.read_text()
    install = text[text.index("RUN --mount=type=secret,id=pip.conf"):].split("\n\n")[0]
    assert "target=/etc/pip.conf" in install and "id=pip-cert" in install and "pip install ." in install
    # Nothing of the machine's pip configuration is copied or passed as a (recorded) build argument.
    declarations = [line for line in text.splitlines() if line.startswith(("COPY", "ARG", "ENV"))]
    assert not any("pip" in line or "cert" in line.lower() for line in declarations), declarations
    final = text[text.rindex("\nFROM "):]
    assert "USER auvsim" in final and "gcc" not in final


@pytest.mark.parametrize(("argv", "message"), [
    (["/etc/passwd"], "MISSION '/etc/passwd': give a file under mission/"),
    (["mission/../README.md"], "give a file under mission/"),
    (["mission/no_such.yaml"], "MISSION 'mission/no_such.yaml': no such file"),
    (["--router", "bogus"], "--router: expected zenohd or auvsim, got 'bogus'"),
    (["--bogus"], "unknown option '--bogus'"),
    ([SHIPPED_MISSION, SHIPPED_MISSION], "one MISSION only"),
    (["--no-build", "--router"], "--router needs a value"),
])
def test_check_compose_rejects_bad_arguments_in_one_line_before_touching_any_engine(
        argv: list[str], message: str) -> None:
    env = {**os.environ, "AUVSIM_ENGINE": "no-such-engine"}  # reaching the engine would be a bug
    res = subprocess.run(["bash", str(CHECK), *argv], capture_output=True, text=True, timeout=60, env=env)
    assert res.returncode == 2
    assert res.stderr.count("\n") == 1 and message in res.stderr, res.stderr
    assert res.stdout == ""
