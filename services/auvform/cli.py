"""The `auvsim` command: a thin layer that parses arguments and calls library functions.

Heavy imports (fmpy, zenoh, numpy, matplotlib) are deferred into each verb so that `auvsim --help`
is instant. User errors (AuvsimError) are printed as one line on stderr with a non-zero exit code;
tracebacks are for bugs only.
"""

from __future__ import annotations

import argparse
import math
import os
import sys
import time
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import TYPE_CHECKING

from auvform import __version__
from auvform.errors import AuvsimError, ConfigError
from auvform.transport.keys import DEFAULT_PREFIX

if TYPE_CHECKING:
    from auvform.config.schema import VehicleSpec
    from auvform.vehicle.check import ProbeInputs


def _cmd_build_fmus(args: argparse.Namespace) -> int:
    from auvform.output_paths import check_output_folder
    from auvform.vehicle.fmu_build import build_fmus

    if args.out is not None:
        check_output_folder(args.out, "--out")
    for path in build_fmus(args.out, fmi=args.fmi):
        print(path)
    return 0


def _pairs(items: Sequence[str], flag: str) -> dict[str, str]:
    out = {}
    for item in items:
        key, sep, value = item.partition("=")
        if not sep or not key or not value:
            raise ConfigError(flag, f"expected ROLE=VARIABLE, got {item!r}")
        out[key.strip()] = value.strip()
    return out


def _probe_inputs(spec: VehicleSpec) -> ProbeInputs:
    """The probes of check-fmu: the vehicle's cruise speed and half its yaw-rate cap, from the mission
    or the FMU's parameters as the planner takes them; ProbeInputs' defaults where it declares none."""
    from auvform.onboard.factory import vehicle_limits
    from auvform.vehicle.check import ProbeInputs

    try:
        limits = vehicle_limits(spec)
    except AuvsimError:
        return ProbeInputs()
    return ProbeInputs(speed=limits.u_cruise, yaw_rate=0.5 * limits.r_max)


def _cmd_check_fmu(args: argparse.Namespace) -> int:
    import json

    from auvform.config.schema import ModelMapping, Ros2Model, VehicleSpec
    from auvform.vehicle.check import ProbeInputs, can_fly, check_fmu, findings_json

    if args.fmu.is_dir():
        raise ConfigError("FILE.fmu", f"{args.fmu} is a folder, not an FMU")
    if not args.fmu.is_file():
        raise ConfigError("FILE.fmu", f"no such file: {args.fmu}")
    parameters: dict[str, float] = {}
    dt = args.dt
    if args.mission is not None:
        from auvform.config.loader import load_mission

        if args.vehicle is None:
            raise ConfigError("--vehicle", "--mission needs --vehicle ID")
        mission = load_mission(args.mission)
        spec = mission.vehicle(args.vehicle)
        if isinstance(spec.model, Ros2Model):
            raise ConfigError("--vehicle", f"{args.vehicle} is a ROS 2 vehicle: check it with "
                              "auvsim check-ros2")
        mapping = spec.model if isinstance(spec.model, ModelMapping) else ModelMapping(builtin=spec.model)
        parameters = dict(spec.parameters)
        dt = mission.timing.control_dt_s if dt is None else dt
        probe = _probe_inputs(spec)
    else:
        units: dict = _pairs(args.unit, "--unit")
        roles = {name: _pairs(getattr(args, name), f"--{name}") for name in ("input", "output", "initial")}
        try:
            mapping = ModelMapping(
                fmu=str(args.fmu), inputs=roles["input"], outputs=roles["output"], initial=roles["initial"],
                units=units, frame=args.frame)
        except ConfigError as exc:
            raise ConfigError(f"--{exc.field.split('.')[0]}", exc.detail) from None
        probe = _probe_inputs(VehicleSpec(id="fmu", role="leader", model=mapping))
    if args.speed is not None or args.yaw_rate is not None:
        probe = ProbeInputs(speed=probe.speed if args.speed is None else args.speed,
                            yaw_rate=probe.yaw_rate if args.yaw_rate is None else args.yaw_rate)
    findings = check_fmu(args.fmu, mapping, parameters, dt=dt or 0.1, probe=probe)
    if args.json:
        print(json.dumps(findings_json(args.fmu, findings), indent=2))
    else:
        for finding in findings:
            print(finding.line())
        print("can fly" if can_fly(findings) else "cannot fly")
    return 0 if can_fly(findings) else 1


def _cmd_check_ros2(args: argparse.Namespace) -> int:
    import json

    from auvform.config.schema import Ros2Model
    from auvform.vehicle.check import can_fly
    from auvform.vehicle.check_ros2 import check_ros2

    namespace, odom_timeout, speed, yaw_rate = args.namespace, 2.0, 1.0, 0.05
    if args.mission is not None:
        from auvform.config.loader import load_mission
        from auvform.onboard.factory import vehicle_limits

        if args.vehicle is None:
            raise ConfigError("--vehicle", "--mission needs --vehicle ID")
        spec = load_mission(args.mission).vehicle(args.vehicle)
        if not isinstance(spec.model, Ros2Model):
            raise ConfigError("--vehicle", f"{args.vehicle} is not a ROS 2 vehicle "
                              f"(model: {spec.model_name})")
        namespace, odom_timeout = spec.model.ros2, spec.model.odom_timeout_s
        limits = vehicle_limits(spec)
        speed, yaw_rate = limits.u_cruise, 0.5 * limits.r_max
    if namespace is None:
        raise ConfigError("NAMESPACE", "give the vehicle's namespace, or --mission and --vehicle")
    findings = check_ros2(namespace, timeout_s=args.timeout, odom_timeout_s=odom_timeout, probe=args.probe,
                          speed=speed if args.speed is None else args.speed,
                          yaw_rate=yaw_rate if args.yaw_rate is None else args.yaw_rate)
    if args.json:
        print(json.dumps({"namespace": namespace, "can_fly": can_fly(findings),
                          "findings": [f.__dict__ for f in findings]}, indent=2))
    else:
        for finding in findings:
            print(finding.line())
        print("can fly" if can_fly(findings) else "cannot fly")
    return 0 if can_fly(findings) else 1


def _cmd_demo(args: argparse.Namespace) -> int:
    from auvform.experiments.demo import run_demo

    run_demo(model=args.model, duration=args.duration)
    return 0


def _add_run_options(p: argparse.ArgumentParser) -> None:
    p.add_argument("--out", type=Path, default=None,
                   help="run folder (default: a new runs/<mission>-<date>-<time>[-N]); one run at a time, "
                   "and a folder that holds a log is refused unless --force")
    p.add_argument("--force", action="store_true", help="replace the log already in --out")
    p.add_argument("--seed", type=int, default=None, help="random seed (overrides the mission's seed)")
    p.add_argument("--set", dest="overrides", action="append", default=[], metavar="PATH=VALUE",
                   help="override a mission field by path, e.g. --set channel.loss.p=0.1 (repeatable)")
    p.add_argument("--transport", choices=("zenoh", "inproc"), default="zenoh",
                   help="zenoh: one OS process per vehicle over Zenoh (default); inproc: all in this process")
    p.add_argument("--realtime", action="store_true", help="pace simulation time to the wall clock")
    p.add_argument("--rtf", type=_positive_number, default=1.0,
                   help="real-time factor with --realtime (default 1)")
    p.add_argument("--connect", default=None, metavar="ENDPOINT",
                   help="use an existing Zenoh router (e.g. tcp/10.0.0.1:7447) instead of starting one")


def _cmd_run(args: argparse.Namespace) -> int:
    from auvform.processes.launcher import run_command

    return run_command(args)


def prepare_agent_interpreter() -> None:
    """Make this interpreter an agent's, before the agent imports anything: without OpenSSL.

    numpy.random imports `secrets`, hence `hmac` and `hashlib`, which map OpenSSL's libcrypto: 3.3 MB
    of every agent's resident memory (/proc/PID/smaps), and an agent needs no cryptography in Python
    (Zenoh's TLS is its own). With `_hashlib` unimportable, `hashlib` and `hmac` fall back to
    CPython's built-in implementations, which give the same digests.
    """
    sys.modules.setdefault("_hashlib", None)  # type: ignore[arg-type]  # None: the import fails


def _cmd_agent(args: argparse.Namespace) -> int:
    prepare_agent_interpreter()
    from auvform.processes.agent_process import main as agent_main

    return agent_main(args)


def _cmd_mission(args: argparse.Namespace) -> int:
    from auvform.processes.mission_process import main as mission_main

    return mission_main(args)


def _cmd_recorder(args: argparse.Namespace) -> int:
    from auvform.processes.recorder_process import main as recorder_main

    return recorder_main(args)


def _cmd_ros2(args: argparse.Namespace) -> int:
    from auvform.processes.ros2_gateway import main as ros2_main

    return ros2_main(args)


def _cmd_router(args: argparse.Namespace) -> int:
    from auvform.processes.router_process import main as router_main

    return router_main(args)


def _cmd_analyze(args: argparse.Namespace) -> int:
    from auvform.ros.bags import is_ros2_bag

    bag_options = [flag for flag, given in (("--mission", args.bag_mission), ("--track", args.track),
                                            ("--depth", args.depth), ("--origin", args.origin),
                                            ("--max-gap", args.max_gap), ("--leader-pose", args.leader_pose))
                   if given]
    if is_ros2_bag(args.mcap):
        from auvform.analysis.bag import analyze_bag_command

        return analyze_bag_command(args.mcap, args.bag_mission, args.track, args.depth, args.origin,
                                   args.max_gap, args.leader_pose, as_json=args.json, plots_dir=args.plots,
                                   csv_dir=args.csv, band_m=args.band)
    if bag_options:

        raise ConfigError(bag_options[0], f"{args.mcap} is an auvsim log, not a ROS 2 bag: "
                          f"{', '.join(bag_options)} apply to bags only")
    from auvform.analysis.report import analyze_command

    return analyze_command(args.mcap, as_json=args.json, plots_dir=args.plots, csv_dir=args.csv,
                           band_m=args.band)


def _cmd_export(args: argparse.Namespace) -> int:
    from auvform.analysis.export import export_command

    return export_command(args.mcap, args.ros2, args.storage)


def _cmd_validate(args: argparse.Namespace) -> int:
    from auvform.analysis.replay import check_replays
    from auvform.config.loader import load_mission, validate
    from auvform.onboard.factory import vehicle_problems

    failed = 0
    for path in args.missions:
        problems = validate(path, args.overrides)
        for problem in problems:
            print(f"auvsim validate: error: {path}: {problem}", file=sys.stderr)
        if problems:
            failed += 1
            continue
        mission = load_mission(path, args.overrides)
        # What every agent checks at its start-up (and `run` before), for every vehicle.
        starts = list(vehicle_problems(mission))
        try:
            check_replays(mission)
        except ConfigError as exc:
            starts.append(exc)
        for cannot in starts:
            print(f"auvsim validate: error: {path}: {cannot.field}: {cannot.detail}", file=sys.stderr)
        if starts:
            failed += 1
            continue
        loss = mission.channel.loss
        lossy = f", mean frame loss {loss.mean_loss:.1%} ({loss.model})" if loss.model != "none" else ""
        print(f"{path}: ok ({len(mission.vehicles)} vehicles, {mission.timing.duration_s:g} s{lossy})")
    return ConfigError.exit_code if failed else 0


def _cmd_paper(args: argparse.Namespace) -> int:
    from auvform.experiments.paper import paper_command

    return paper_command(args)


def _positive_int(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        value = 0
    if value < 1:
        raise argparse.ArgumentTypeError(f"must be a whole number >= 1 (got {text!r})")
    return value


def _finite_number(text: str, ok: Callable[[float], bool], requirement: str) -> float:
    try:
        value = float(text)
    except ValueError:
        value = math.nan
    if not (math.isfinite(value) and ok(value)):
        raise argparse.ArgumentTypeError(f"must be a finite number {requirement} (got {text!r})")
    return value


def _positive_number(text: str) -> float:
    return _finite_number(text, lambda v: v > 0.0, "> 0")


def _nonzero_number(text: str) -> float:
    return _finite_number(text, lambda v: v != 0.0, "other than 0")


def _port(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        value = -1
    if not 0 <= value <= 65535:
        raise argparse.ArgumentTypeError(f"must be a port number in 0..65535 (got {text!r})")
    return value


def _bench_cases(text: str) -> list[tuple[int, str]]:
    from auvform.experiments.bench import parse_cases

    return parse_cases(text)


def _cmd_bench(args: argparse.Namespace) -> int:
    from auvform.experiments.bench import bench_command

    return bench_command(args)


def _cmd_sweep(args: argparse.Namespace) -> int:
    from auvform.experiments.sweep import sweep_command

    return sweep_command(args)


def _cmd_study(args: argparse.Namespace) -> int:
    from auvform.experiments.study import study_command

    return study_command(args)


def _cmd_tune(args: argparse.Namespace) -> int:
    from auvform.experiments.tune import tune_command

    return tune_command(args)


def _cmd_link_budget(args: argparse.Namespace) -> int:
    from auvform.experiments.link_budget import link_budget_command

    return link_budget_command(args)


def _run_id(text: str) -> str:
    from auvform.transport.keys import check_segment

    try:
        return check_segment(text, "run id")
    except ValueError as exc:
        raise argparse.ArgumentTypeError(str(exc)) from None


def _key_prefix(text: str) -> str:
    from auvform.transport.keys import check_segment

    try:
        for part in text.split("/"):
            check_segment(part, "key prefix")
    except ValueError:
        raise argparse.ArgumentTypeError(f"key prefix {text!r} is not a valid key segment (letters, digits, "
                                         "'-', '_')") from None
    return text


def _add_service_options(p: argparse.ArgumentParser) -> None:
    p.add_argument("--mission", type=Path, required=True, help="mission file (YAML)")
    p.add_argument("--set", dest="overrides", action="append", default=[], metavar="PATH=VALUE")
    p.add_argument("--seed", type=int, default=None)
    p.add_argument("--run-id", type=_run_id, required=True,
                   help="run identifier shared by every process of the run")
    p.add_argument("--prefix", type=_key_prefix, default=DEFAULT_PREFIX,
                   help=f"Zenoh key prefix (default: {DEFAULT_PREFIX})")
    p.add_argument("--connect", action="append", default=[], metavar="ENDPOINT",
                   help="Zenoh router endpoint to connect to (repeatable)")
    p.add_argument("--zenoh-config", type=Path, default=None, help="Zenoh JSON5 config file (TLS, ACL)")
    p.add_argument("--realtime", action="store_true")
    p.add_argument("--rtf", type=_positive_number, default=1.0)


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of `auvsim` and its verbs."""
    parser = argparse.ArgumentParser(
        prog="auvsim", description="Leader-follower AUV formations: distributed co-simulation over Zenoh, "
        "FMU vehicles, a modelled acoustic link, MCAP logs.")
    parser.add_argument("--version", action="version", version=f"auvsim {__version__}")
    sub = parser.add_subparsers(dest="verb", required=True, metavar="VERB")

    p = sub.add_parser("build-fmus", help="build the vehicle FMUs and print their paths")
    p.add_argument("--out", type=Path, default=None, help="output directory (default: the FMU cache)")
    p.add_argument("--fmi", type=int, choices=(2, 3), default=2, help="FMI version to build (default 2)")
    p.set_defaults(func=_cmd_build_fmus)

    p = sub.add_parser("check-fmu", help="check that an FMU behaves like a vehicle before flying it")
    p.add_argument("fmu", type=Path, metavar="FILE.fmu")
    p.add_argument("--mission", type=Path, default=None, help="take the mapping from this mission's vehicle")
    p.add_argument("--vehicle", default=None, metavar="ID", help="the vehicle of --mission")
    p.add_argument("--input", action="append", default=[], metavar="ROLE=VAR", help="u_ref r_ref z_ref")
    p.add_argument("--output", action="append", default=[], metavar="ROLE=VAR",
                   help="x y z phi theta psi u v w p q r")
    p.add_argument("--initial", action="append", default=[], metavar="ROLE=VAR", help="x y z psi u")
    p.add_argument("--unit", action="append", default=[], metavar="VAR=UNIT",
                   help="rad deg rad/s deg/s m m/s")
    p.add_argument("--frame", choices=("NED", "ENU"), default="NED")
    p.add_argument("--dt", type=_positive_number, default=None,
                   help="control period (default: the mission's, or 0.1 s)")
    p.add_argument("--speed", type=_positive_number, default=None, help="surge speed of the probes (m/s)")
    p.add_argument("--yaw-rate", type=_nonzero_number, default=None,
                   help="yaw rate of the turn probe (rad/s)")
    p.add_argument("--json", action="store_true", help="the findings as JSON")
    p.set_defaults(func=_cmd_check_fmu)

    p = sub.add_parser("check-ros2", help="check that a ROS 2 vehicle is there and speaks the interface "
                       "(needs the [ros2] extra)")
    p.add_argument("namespace", nargs="?", default=None, metavar="NAMESPACE")
    p.add_argument("--mission", type=Path, default=None,
                   help="take the namespace and limits from this mission")
    p.add_argument("--vehicle", default=None, metavar="ID", help="the vehicle of --mission")
    p.add_argument("--timeout", type=float, default=10.0, help="how long to wait for its odometry (s)")
    p.add_argument("--probe", action="store_true",
                   help="also drive it: straight, then turning left, 10 s each (it moves!)")
    p.add_argument("--speed", type=_positive_number, default=None, help="surge speed of the probe (m/s)")
    p.add_argument("--yaw-rate", type=_nonzero_number, default=None,
                   help="yaw rate of the turn probe (rad/s, + left)")
    p.add_argument("--json", action="store_true", help="the findings as JSON")
    p.set_defaults(func=_cmd_check_ros2)

    p = sub.add_parser("demo", help="fly one vehicle FMU through a short manoeuvre and print its track")
    p.add_argument("--model", default="Remus100", choices=("Remus100", "Unicycle"))
    p.add_argument("--duration", type=_positive_number, default=60.0, help="simulated seconds (default 60)")
    p.set_defaults(func=_cmd_demo)

    p = sub.add_parser("run", help="run a mission (router, recorder, mission service, one process per AUV)")
    p.add_argument("mission", type=Path, nargs="?", help="mission file (YAML)")
    p.add_argument("--from", dest="from_run", type=Path, default=None, metavar="RUN.mcap",
                   help="repeat the run recorded in RUN.mcap (same mission, overrides and seed)")
    p.add_argument("--live", nargs="?", type=_port, const=8765, default=None, metavar="PORT",
                   help="also serve the run live to Foxglove or Lichtblick over WebSocket (default port "
                   "8765, 0: a free one; a lockstep run waits for a first viewer)")
    p.add_argument("--quiet", action="store_true", help="no progress output")
    p.add_argument("--ros2", action="store_true",
                   help="also publish the run on ROS 2 (auvsim ros2; needs the [ros2] extra, docs/ros2.md)")
    _add_run_options(p)
    p.add_argument("--ray-address", default=None, metavar="ADDR",
                   help="place the run's processes across this Ray cluster's nodes (zenoh only; needs "
                   "the [cluster] extra), e.g. 10.0.0.1:6379 or auto")
    p.set_defaults(func=_cmd_run)

    p = sub.add_parser("validate", help="check mission files (every problem of each, with its field)")
    p.add_argument("missions", type=Path, nargs="+")
    p.add_argument("--set", dest="overrides", action="append", default=[], metavar="PATH=VALUE")
    p.set_defaults(func=_cmd_validate)

    p = sub.add_parser("agent", help="run one AUV (for distributed deployment)")
    _add_service_options(p)
    p.add_argument("--id", dest="vehicle_id", required=True, help="vehicle id from the mission")
    p.set_defaults(func=_cmd_agent)

    p = sub.add_parser("mission", help="run the mission service (time coordination, formation changes)")
    _add_service_options(p)
    p.add_argument("--progress", action="store_true", help="show a progress line on stderr")
    p.set_defaults(func=_cmd_mission)

    p = sub.add_parser("recorder", help="record a run to MCAP")
    _add_service_options(p)
    p.add_argument("--out", type=Path, required=True, help="MCAP file to write")
    p.add_argument("--live", type=_port, default=None, metavar="PORT")
    p.set_defaults(func=_cmd_recorder)

    p = sub.add_parser("ros2", help="publish a run on ROS 2: odometry, delivered poses, /clock, formation "
                       "markers (needs the [ros2] extra)")
    _add_service_options(p)
    p.set_defaults(func=_cmd_ros2)

    p = sub.add_parser("router", help="run a Zenoh router (for runs without an external zenohd)")
    p.add_argument("--listen", action="append", default=[], metavar="ENDPOINT",
                   help="endpoint to listen on (default tcp/127.0.0.1:7447; repeatable)")
    p.add_argument("--zenoh-config", type=Path, default=None)
    p.set_defaults(func=_cmd_router)

    p = sub.add_parser("analyze", help="metrics, plots and tables from a run's MCAP log or a ROS 2 bag")
    p.add_argument("mcap", type=Path, metavar="RUN.mcap|BAG",
                   help="our run log, or a ROS 2 bag (rosbag2 folder, .mcap or .db3; needs the [bags] extra)")
    p.add_argument("--mission", dest="bag_mission", type=Path, default=None, metavar="FLEET.yaml",
                   help="for a bag: the mission that says who is who")
    p.add_argument("--track", action="append", default=[], metavar="ID=TOPIC",
                   help="for a bag: the topic of a vehicle's pose (Odometry, PoseStamped, "
                   "PoseWithCovarianceStamped or NavSatFix; repeatable; else vehicles[].track)")
    p.add_argument("--depth", action="append", default=[], metavar="ID=TOPIC",
                   help="for a bag: a vehicle's depth topic (Float64/Float32 depth, or a pose's up)")
    p.add_argument("--origin", default=None, metavar="LAT,LON[,ALT]",
                   help="for a bag: the local origin of NavSatFix tracks (default: the first fix)")
    p.add_argument("--leader-pose", action="append", default=[], metavar="ID=TOPIC",
                   help="for a bag: the poses a follower's modem delivered, for its age of information "
                   "(default /<id>/leader_pose where the bag has it)")
    p.add_argument("--max-gap", type=float, default=None, metavar="S",
                   help="for a bag: samples further apart are a gap (default: max(2 s, 5 sample periods))")
    p.add_argument("--json", action="store_true", help="print the metrics as JSON")
    p.add_argument("--plots", type=Path, default=None, metavar="DIR", help="write PNG plots into DIR")
    p.add_argument("--csv", type=Path, default=None, metavar="DIR", help="write tidy CSV tables into DIR")
    p.add_argument("--band", type=float, default=None, metavar="M",
                   help="settling band in metres (default: 5 %% of l_d)")
    p.set_defaults(func=_cmd_analyze)

    p = sub.add_parser("export", help="write a run's MCAP log as a ROS 2 bag (needs the [bags] extra)")
    p.add_argument("mcap", type=Path, metavar="RUN.mcap")
    p.add_argument("--ros2", type=Path, required=True, metavar="OUT",
                   help="the bag to write: OUT.mcap or OUT.db3 (one storage file), or a rosbag2 folder OUT")
    p.add_argument("--storage", choices=("mcap", "sqlite3"), default=None,
                   help="storage format (default: from OUT's suffix, else mcap)")
    p.set_defaults(func=_cmd_export)

    p = sub.add_parser("paper", help="reproduce the paper's scenarios and print the table of figures")
    p.add_argument("--vehicle", choices=("Unicycle", "Remus100", "both"), default="both")
    p.add_argument("--markdown", action="store_true", help="print a Markdown table")
    p.set_defaults(func=_cmd_paper)

    from auvform.experiments import cli_options  # light: argparse only

    p = sub.add_parser("sweep", help="run a mission over a grid of parameters and seeds, in parallel")
    cli_options.add_sweep_arguments(p)
    p.set_defaults(func=_cmd_sweep)

    p = sub.add_parser("study", help="run a shipped study (several sweeps) and write its table and figures")
    cli_options.add_study_arguments(p)
    p.set_defaults(func=_cmd_study)

    p = sub.add_parser("tune", help="find the controller gains that minimise a metric (derivative-free)")
    cli_options.add_tune_arguments(p)
    p.set_defaults(func=_cmd_tune)

    p = sub.add_parser("link-budget", help="TL, noise, SNR, BER, FER and delay against range on a physical "
                       "channel (size a formation)")
    p.add_argument("mission", type=Path, nargs="?", help="mission file (YAML) with a physical channel")
    p.add_argument("--preset", default=None, metavar="NAME",
                   help="a physical channel preset instead of a mission (unetstack_basic, desert_bpsk, "
                        "micromodem_phy)")
    p.add_argument("--set", dest="overrides", action="append", default=[], metavar="PATH=VALUE",
                   help="override a field, e.g. --set channel.propagation.noise.shipping=1 (repeatable)")
    p.add_argument("--ranges", default=None, metavar="R1,R2,...",
                   help="ranges in metres (default: eight round steps to 1.5 times where P_deliver "
                        "falls below 0.5)")
    p.add_argument("--json", action="store_true",
                   help="print {rows: [{range_m, tl_db, nl_db, snr_db, ber, fer, delay_s, p_deliver}], "
                        "half_delivery_range_m, searched_up_to_m}")
    p.add_argument("--plot", type=Path, default=None, metavar="FILE.png",
                   help="plot the delivery probability against range, marking where it falls below 0.5")
    p.set_defaults(func=_cmd_link_budget)

    p = sub.add_parser("bench", help="measure co-simulation throughput (inproc vs zenoh) and agent memory")
    p.add_argument("--duration", type=_positive_number, default=600.0)
    p.add_argument("--quick", action="store_true", help="a shorter run for a smoke check")
    p.add_argument("--repeat", type=_positive_int, default=1, metavar="N",
                   help="run each zenoh case N times and report the median (stepping varies ~10%% "
                        "between runs on a loaded machine)")
    p.add_argument("--ros2", action="store_true",
                   help="also run each zenoh case with --ros2 (alternating) and print the ratio of RTFs")
    p.add_argument("--cases", type=_bench_cases, default=None, metavar="N:CHANNEL,...",
                   help="the cases to run, e.g. 3:tdma4s,64:tdma4s (channels: perfect, tdma4s, physical; "
                        "default: 3 and 16 vehicles on each, 64 on tdma4s)")
    p.add_argument("--python", type=Path, default=None, metavar="PATH",
                   help="run the missions with this interpreter (another checkout's venv), measured by "
                        "this one's harness")
    p.add_argument("--no-inproc", action="store_true", help="skip the in-process runs")
    p.add_argument("--json", action="store_true",
                   help="print a list with one object per case (vehicles, channel, stepping_s, rtf, "
                        "cpu_us_per_vehicle_tick, rss_max_mb, startup_s, pdr, ...)")
    p.set_defaults(func=_cmd_bench)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the `auvsim` console script."""
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        profile_dir = os.environ.get("AUVSIM_PROFILE_DIR")
        if profile_dir:  # performance work: every process of a run writes its own cProfile stats
            import cProfile

            name = f"{args.verb}-{getattr(args, 'vehicle_id', '') or os.getpid()}.prof"
            # The main thread's CPU time, not wall time: with a fleet sharing the cores, a wall-clock
            # profile shows every function stretched by the time its process waited for a core.
            with cProfile.Profile(time.thread_time) as prof:
                try:
                    return int(args.func(args) or 0)
                finally:
                    prof.dump_stats(str(Path(profile_dir) / name))
        return int(args.func(args) or 0)
    except AuvsimError as exc:
        from auvform.subprocesses import report_error

        print(f"auvsim {args.verb}: error: {exc}", file=sys.stderr)
        report_error(str(exc))
        return exc.exit_code
    except KeyboardInterrupt:
        print(f"auvsim {args.verb}: interrupted", file=sys.stderr)
        return 130
    except BrokenPipeError:  # e.g. `auvsim analyze RUN.mcap | head`: the reader has gone, not an error
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 0


# Verbs that load vehicle FMUs into this process (an in-process run loads them all).
_FMU_VERBS = ("agent", "demo", "check-fmu")


def _loads_fmus(argv: Sequence[str]) -> bool:
    """Whether `argv` (already accepted by `main`) loads FMUs into this process: `agent`, `demo`,
    `check-fmu`, or `run ... --transport inproc`."""
    if not argv:
        return False
    if argv[0] in _FMU_VERBS:
        return True
    if argv[0] != "run":
        return False
    transport = argparse.ArgumentParser(add_help=False, exit_on_error=False)
    transport.add_argument("--transport")
    try:
        known, _ = transport.parse_known_args(argv[1:])
    except argparse.ArgumentError:
        return False
    return known.transport == "inproc"


def entry() -> None:
    """The `auvsim` command, and `python -m auvform.cli`."""
    argv = sys.argv[1:]
    code = main(argv)
    if _loads_fmus(argv):
        # Everything is written and closed: skip the interpreter's teardown, in which a PythonFMU's
        # embedded code aborts the process now and then ("corrupted double-linked list", after the
        # log and the summary were complete), more often on a loaded machine and after failed
        # instances, whose libraries FMI leaves loaded.
        sys.stdout.flush()
        sys.stderr.flush()
        os._exit(code)
    sys.exit(code)


if __name__ == "__main__":
    entry()
