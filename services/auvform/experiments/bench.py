"""`auvsim bench`: co-simulation throughput, `inproc` against `zenoh` lockstep, CPU time, start-up and
agent memory.

The default cases: 1 leader + 2 followers and 1 leader + 15 followers (REMUS 100, 10 Hz control, line
abreast), each with a perfect channel, with a realistic one (TDMA cycle 4 s, 5 kbit/s PSK modems) and
with the physical `desert_bpsk` link on that TDMA plan; and 1 leader + 63 followers on the TDMA
link, whose cycle is as long as the fleet needs (`bench_tdma`). Each case runs in process
(`--transport inproc`) and over Zenoh (`auvsim run`), every run a child process of the interpreter
`--python` names (default: this one), so that one harness can measure another checkout's code.

Measured from outside the runs:

* stepping time, from the log: the mission service's first grant (the `JOINED` events' wall time)
  and its `stepping_s` (`MISSION_END`); the real-time factor is simulated time over it;
* start-up, from starting `auvsim run` to the first grant;
* CPU time of every process of the run (psutil samples of the process tree every `SAMPLE_S`; the CPU
  at the first grant and at the end of stepping extrapolated from the interval before each), per
  simulated vehicle-second and per vehicle-tick, and the whole run's CPU (the run's rusage, exact);
* the peak resident set of each process, by role (agent, mission, recorder, router, launcher);
* the packet delivery ratio on the formation links, from the log (`analysis.metrics`).
"""

from __future__ import annotations

import argparse
import bisect
import json
import math
import os
import resource
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import psutil
import yaml

from auvform.errors import ConfigError
from auvform.subprocesses import auvsim_argv, auvsim_verb

CHANNELS = ("perfect", "tdma4s", "physical")
# (followers, channel): 3 and 16 vehicles on every channel, 64 on TDMA only (a perfect channel at 64
# vehicles is 64 x 63 receptions per tick: minutes per run, and the physical one adds little to what
# 16 vehicles show).
DEFAULT_CASES: tuple[tuple[int, str], ...] = (
    *((2, c) for c in CHANNELS), *((15, c) for c in CHANNELS), (63, "tdma4s"))
# A fleet this large flies a shorter mission by default: stepping 64 vehicles is the slow part.
LARGE_FLEET = 32
LARGE_FLEET_DURATION_S = 300.0
SAMPLE_S = 0.05
SOUND_SPEED = 1500.0  # m/s: the benchmark channels' (micromodem_psk's and desert_bpsk's)
BIT_RATE = 5000.0  # bit/s: both benchmark channels'
TDMA_MARGIN_S = 0.01


def fleet_propagation_s(vehicles: list[dict]) -> float:
    """The longest propagation delay between two vehicles of a benchmark fleet at their start (s)."""
    xy = [(v["initial"]["x"], v["initial"]["y"]) for v in vehicles]
    return max(math.dist(a, b) for a in xy for b in xy) / SOUND_SPEED


def bench_tdma(vehicles: list[dict]) -> dict[str, float]:
    """The TDMA plan of a benchmark fleet: the 4 s cycle (slot 4/n, guard min(50 ms, 1/n s)) where
    its slot holds a frame's airtime and the propagation across the fleet (3 and 16 vehicles);
    otherwise a guard that covers that propagation (rounded up to 10 ms) and a slot of guard +
    airtime + 10 ms (64 vehicles: a 31 s cycle)."""
    from auvform.messages import FRAME_BITS

    n = len(vehicles)
    airtime = FRAME_BITS / BIT_RATE
    propagation = fleet_propagation_s(vehicles)
    slot, guard = 4.0 / n, min(0.05, 1.0 / n)
    if slot >= airtime + propagation + TDMA_MARGIN_S:
        return {"slot_s": slot, "guard_s": guard}
    guard = math.ceil(propagation * 100.0) / 100.0
    return {"slot_s": round(guard + airtime + TDMA_MARGIN_S, 3), "guard_s": guard}


def bench_mission(n_followers: int, channel: str, duration_s: float) -> dict:
    """Raw mission data for a benchmark case."""
    vehicles = [{"id": "leader", "role": "leader", "model": "Remus100", "guidance": "los",
                 "initial": {"x": 0, "y": 0, "z": 10, "psi": 0, "u": 1.5}}]
    for i in range(n_followers):
        side = 1 if i % 2 == 0 else -1
        rank = i // 2 + 1
        vehicles.append({
            "id": f"f{i + 1}", "role": "follower", "model": "Remus100", "leader": "leader",
            "initial": {"x": -2.0, "y": side * rank * 10.0 + 1.0, "z": 10, "psi": 0, "u": 1.5},
            "formation": {"l_d": rank * 10.0, "alpha_d": side * 1.5707963267948966},
            "controller": {"kind": "lalpha", "horizon_s": 5.0},
        })
    n = len(vehicles)
    chan: dict | str
    tdma = bench_tdma(vehicles)
    if channel == "perfect":
        chan = "perfect"
    elif channel == "physical":  # the tdma4s plan on DESERT's BPSK link: SNR/SINR per reception
        chan = {"preset": "desert_bpsk", "bit_rate": 5000.0, "tdma": tdma}
    else:
        chan = {"preset": "micromodem_psk", "tdma": tdma}
    return {
        "name": f"bench-{n}-{channel}",
        "seed": 1,
        "timing": {"duration_s": duration_s, "control_dt_s": 0.1, "telemetry_batch_ticks": 200},
        "vehicles": vehicles,
        "leader_trajectory": {"type": "line", "start": [0, 0], "heading": 0, "speed": 1.5, "depth": 10},
        "channel": chan,
    }


# Run in a child process by the interpreter under test: only what every version of run_inproc has.
_INPROC_DRIVER = """
import json, sys, time
from pathlib import Path
import yaml
from auvform.config.loader import mission_from_data
try:
    from auvform.in_process import run_inproc
except ImportError:  # a version from before the engine left transport/ (a base measured by compare.sh)
    from auvform.transport.inproc import run_inproc
path, out = Path(sys.argv[1]), Path(sys.argv[2])
mission = mission_from_data(yaml.safe_load(path.read_text()))
marks = []
def progress(t):
    if not marks:
        marks.append((time.monotonic(), time.process_time()))
run_inproc(mission, out, mission_path=path, progress=progress)
wall, cpu = time.monotonic(), time.process_time()
w0, c0 = marks[0] if marks else (wall, cpu)
print(json.dumps({"stepping_s": wall - w0, "cpu_s": cpu - c0}))
"""


@dataclass
class _Sampler:
    """Samples the process tree of a run: CPU (user + system) and RSS of each process."""

    root: psutil.Process
    procs: dict[int, psutil.Process]
    role: dict[int, str]
    cpu: dict[int, float]
    rss: dict[int, int]
    samples: list[tuple[float, float]]  # (time.time(), cumulative CPU s of every process seen)
    per_pid: list[dict[int, float]]  # each sample's CPU s by process

    @classmethod
    def of(cls, pid: int) -> _Sampler:
        root = psutil.Process(pid)
        return cls(root, {pid: root}, {pid: "launcher"}, {}, {}, [], [])

    def refresh(self) -> None:
        try:
            children = self.root.children(recursive=True)
            launcher_argv = self.root.cmdline()
        except psutil.Error:
            return
        for child in children:
            self.procs.setdefault(child.pid, child)
            if self.role.get(child.pid, "other") != "other":
                continue
            try:
                argv = child.cmdline()
            except psutil.Error:
                argv = []
            # The launcher's children are `auvsim VERB`: agent, mission, recorder, router; a process forked
            # but not yet exec'd still shows the launcher's command line: asked again at the next refresh.
            verb = auvsim_verb(argv) if argv != launcher_argv else None
            self.role[child.pid] = verb if verb is not None else "other"

    def sample(self) -> None:
        now = time.time()
        for pid, p in list(self.procs.items()):
            try:
                with p.oneshot():
                    t = p.cpu_times()
                    rss = p.memory_info().rss
            except psutil.Error:  # it has ended: keep what it had
                del self.procs[pid]
                continue
            self.cpu[pid] = t.user + t.system
            self.rss[pid] = max(self.rss.get(pid, 0), rss)
        self.samples.append((now, sum(self.cpu.values())))
        self.per_pid.append(dict(self.cpu))

    def _index(self, t: float) -> int:
        return bisect.bisect_right([s[0] for s in self.samples], t) - 1

    def cpu_at(self, t: float) -> float:
        """The tree's cumulative CPU at wall time `t`: the last sample before it plus the rate of the
        interval before that sample times the time since (the rate changes at a phase boundary)."""
        i = self._index(t)
        if i < 0:
            return 0.0
        t_i, c_i = self.samples[i]
        if i == 0:
            return c_i
        t_p, c_p = self.samples[i - 1]
        rate = (c_i - c_p) / (t_i - t_p) if t_i > t_p else 0.0
        if i + 1 < len(self.samples):  # never beyond the next sample
            return min(c_i + rate * (t - t_i), self.samples[i + 1][1])
        return c_i + rate * (t - t_i)

    def cpu_by_role(self, t: float) -> dict[str, float]:
        """CPU s of each role's processes (summed) at the last sample before wall time `t` (to the
        sampling interval: coarser than `cpu_at`)."""
        i = self._index(t)
        out: dict[str, float] = {}
        for pid, cpu in (self.per_pid[i] if i >= 0 else {}).items():
            role = self.role.get(pid, "other")
            out[role] = out.get(role, 0.0) + cpu
        return dict(sorted(out.items()))


def _log_times(mcap: Path) -> tuple[float | None, float | None]:
    """(wall time of the first grant, stepping seconds) from a Zenoh run's mission events."""
    from auvform.analysis.load import load_run
    from auvform.messages import EventKind

    events = load_run(mcap).mission_events
    joined = [ev.wall_time for ev in events if ev.kind is EventKind.JOINED and ev.wall_time]
    ends = [ev for ev in events if ev.kind is EventKind.MISSION_END]
    return (max(joined) if joined else None), (ends[-1].stepping_s if ends else None)


def _difference(after: dict[str, float], before: dict[str, float]) -> dict[str, float]:
    return {k: v - before.get(k, 0.0) for k, v in after.items()}


def formation_pdr(mcap: Path) -> float | None:
    """The packet delivery ratio on the formation links of a run's log (None without frames)."""
    from auvform.analysis.load import load_run
    from auvform.analysis.metrics import run_metrics

    return run_metrics(load_run(mcap))["packet_delivery_ratio"]


def _n_ticks(raw: dict) -> int:
    return round(raw["timing"]["duration_s"] / raw["timing"]["control_dt_s"])


def run_inproc_case(raw: dict, workdir: Path, python: str) -> dict[str, Any]:
    """One in-process run of a case (`run_inproc` in a child process of `python`)."""
    mission_path = workdir / f"{raw['name']}.yaml"
    mission_path.write_text(yaml.safe_dump(raw))
    out = workdir / f"{raw['name']}-inproc"
    out.mkdir(parents=True, exist_ok=True)
    started = time.monotonic()
    res = subprocess.run([python, "-c", _INPROC_DRIVER, str(mission_path), str(out / "run.mcap")],
                         capture_output=True, text=True, timeout=3600)
    wall = time.monotonic() - started
    if res.returncode != 0:
        raise RuntimeError(f"benchmark run failed: {res.stderr[-2000:]}")
    got = json.loads(res.stdout.strip().splitlines()[-1])
    n = len(raw["vehicles"])
    return {"wall_s": wall, "stepping_s": got["stepping_s"],
            "rtf": raw["timing"]["duration_s"] / got["stepping_s"],
            "cpu_us_per_vehicle_tick": got["cpu_s"] / (n * _n_ticks(raw)) * 1e6, "mcap": out / "run.mcap"}


def run_zenoh_case(raw: dict, workdir: Path, python: str, extra: tuple[str, ...] = (),
                   timeout_s: float = 3600.0) -> dict[str, Any]:
    """One `auvsim run` of a case (Zenoh lockstep), sampled from outside."""
    mission_path = workdir / f"{raw['name']}.yaml"
    mission_path.write_text(yaml.safe_dump(raw))
    # A new folder for every run: --repeat reruns a case, and older versions of `auvsim run` have no
    # --force to replace a log.
    out = Path(tempfile.mkdtemp(prefix=f"{raw['name']}-zenoh{''.join(extra)}-", dir=workdir))
    n, duration = len(raw["vehicles"]), raw["timing"]["duration_s"]
    children_before = resource.getrusage(resource.RUSAGE_CHILDREN)
    self_before = resource.getrusage(resource.RUSAGE_SELF)
    epoch, started = time.time(), time.monotonic()
    with (workdir / f"{out.name}.log").open("w+") as log:
        proc = subprocess.Popen(auvsim_argv("run", str(mission_path), "--out", str(out), "--quiet", *extra,
                                            python=python), stdout=subprocess.DEVNULL, stderr=log)
        sampler = _Sampler.of(proc.pid)
        deadline = started + timeout_s
        k = 0
        while proc.poll() is None:
            if time.monotonic() > deadline:
                proc.kill()
                proc.wait()
                raise RuntimeError("benchmark run did not finish")
            if k % 5 == 0:  # finding new processes reads every process's stat: not every sample
                sampler.refresh()
            sampler.sample()
            k += 1
            time.sleep(SAMPLE_S)
        wall = time.monotonic() - started
        if proc.returncode != 0:
            log.seek(0)
            raise RuntimeError(f"benchmark run failed: {log.read()[-2000:]}")
    children_after = resource.getrusage(resource.RUSAGE_CHILDREN)
    self_after = resource.getrusage(resource.RUSAGE_SELF)
    first_grant, stepping = _log_times(out / "run.mcap")
    if first_grant is None or stepping is None:
        raise RuntimeError(f"{out / 'run.mcap'}: no first grant or stepping time in the log")
    cpu_step = sampler.cpu_at(first_grant + stepping) - sampler.cpu_at(first_grant)
    rss: dict[str, float] = {}
    for pid, peak in sampler.rss.items():
        role = sampler.role[pid]
        rss[role] = max(rss.get(role, 0.0), peak / 2**20)
    agents = [sampler.rss[p] / 2**20 for p, r in sampler.role.items() if r == "agent" and p in sampler.rss]
    return {
        "wall_s": wall, "stepping_s": stepping, "rtf": duration / stepping,
        "startup_s": first_grant - epoch,
        # The run's end: the recorder writing what it still holds, the launcher's summary of the log.
        "finish_s": wall - (first_grant - epoch) - stepping,
        "cpu_startup_s": sampler.cpu_at(first_grant),
        "cpu_startup_by_role_s": sampler.cpu_by_role(first_grant),
        "cpu_stepping_by_role_s": _difference(sampler.cpu_by_role(first_grant + stepping),
                                              sampler.cpu_by_role(first_grant)),
        "cpu_stepping_s": cpu_step,
        "cpu_total_s": (children_after.ru_utime + children_after.ru_stime
                        - children_before.ru_utime - children_before.ru_stime),
        "cpu_s_per_vehicle_s": cpu_step / (n * duration),
        "cpu_us_per_vehicle_tick": cpu_step / (n * _n_ticks(raw)) * 1e6,
        "sampler_cpu_s": (self_after.ru_utime + self_after.ru_stime
                          - self_before.ru_utime - self_before.ru_stime),
        "rss_max_mb": max(agents) if agents else None,
        "rss_by_role_mb": dict(sorted(rss.items())),
        "agents": len(agents),
        "mcap": out / "run.mcap",
    }


def parse_cases(text: str) -> list[tuple[int, str]]:
    """`N:CHANNEL,...` (vehicles, channel) into (followers, channel) pairs."""
    cases = []
    for item in text.split(","):
        n, _, channel = item.strip().partition(":")
        if channel not in CHANNELS or not n.isdigit() or not 2 <= int(n) <= 255:  # 255: modem addresses
            raise argparse.ArgumentTypeError(f"a case is VEHICLES:CHANNEL with VEHICLES in 2..255 and "
                                             f"CHANNEL one of {', '.join(CHANNELS)} (got {item!r})")
        cases.append((int(n) - 1, channel))
    return cases


def _median(runs: list[dict], key: str) -> float:
    values = sorted(r[key] for r in runs)
    m = len(values) // 2
    return values[m] if len(values) % 2 else 0.5 * (values[m - 1] + values[m])


def bench_case(n_followers: int, channel: str, duration: float, workdir: Path, python: str, repeat: int,
               inproc: bool = True, ros2: bool = False) -> dict[str, Any]:
    """Run one case (inproc once, zenoh `repeat` times, alternating with --ros2 runs if `ros2`) and
    return its JSON object: medians over the zenoh runs, RSS the largest of all."""
    raw = bench_mission(n_followers, channel, duration)
    a = run_inproc_case(raw, workdir, python) if inproc else None
    runs, ros2_runs = [], []
    for _ in range(repeat):  # alternating, so that both see the same machine load
        runs.append(run_zenoh_case(raw, workdir, python))
        if ros2:
            ros2_runs.append(run_zenoh_case(raw, workdir, python, ("--ros2",)))
    rss_all = [r["rss_max_mb"] for r in runs if r["rss_max_mb"] is not None]
    by_role: dict[str, float] = {}
    for r in runs:
        for role, mb in r["rss_by_role_mb"].items():
            by_role[role] = max(by_role.get(role, 0.0), mb)
    case: dict[str, Any] = {
        "vehicles": n_followers + 1,
        "channel": channel,
        "duration_s": duration,
        "runs": len(runs),
        **{key: _median(runs, key) for key in (
            "stepping_s", "wall_s", "startup_s", "finish_s", "cpu_startup_s", "cpu_stepping_s", "cpu_total_s",
            "cpu_s_per_vehicle_s", "cpu_us_per_vehicle_tick", "sampler_cpu_s")},
        "rtf_range": [min(r["rtf"] for r in runs), max(r["rtf"] for r in runs)],
        "rss_max_mb": max(rss_all) if rss_all else None,
        "rss_by_role_mb": dict(sorted(by_role.items())),
        "pdr": formation_pdr(runs[0]["mcap"]),
    }
    case["rtf"] = duration / case["stepping_s"]
    if a is not None:
        case["inproc"] = {k: a[k] for k in ("wall_s", "stepping_s", "rtf", "cpu_us_per_vehicle_tick")}
    for key in ("cpu_startup_by_role_s", "cpu_stepping_by_role_s"):  # the median run's, by stepping time
        case[key] = sorted(runs, key=lambda r: r["stepping_s"])[len(runs) // 2][key]
    if ros2_runs:
        case["ros2"] = {"stepping_s": _median(ros2_runs, "stepping_s"),
                        "rtf": duration / _median(ros2_runs, "stepping_s")}
    return case


def case_duration(n_followers: int, duration: float, quick: bool) -> float:
    """The mission length of a case: `duration`, 60 s when `quick`, at most 300 s for a large fleet."""
    if quick:
        return 60.0
    return min(duration, LARGE_FLEET_DURATION_S) if n_followers + 1 > LARGE_FLEET else duration


_HEADER = (f"{'vehicles':>8} {'channel':>9} | {'inproc RTF':>10} | {'start':>6} {'end':>6} "
           f"{'zenoh step':>10} {'zenoh RTF':>9} {'z/inproc':>8} | {'CPU us/vtick':>12} {'CPU/veh-s':>9} "
           f"| {'agent RSS':>9} | {'PDR':>5}")


def _row(c: dict[str, Any]) -> str:
    inproc = c.get("inproc")
    a_rtf = f"{inproc['rtf']:>9.0f}x" if inproc else f"{'-':>10}"
    ratio = f"{c['rtf'] / inproc['rtf']:>8.2f}" if inproc else f"{'-':>8}"
    rss = f"{c['rss_max_mb']:.0f} MB" if c["rss_max_mb"] is not None else "n/a"
    pdr = f"{c['pdr']:.3f}" if c["pdr"] is not None else "-"
    lo, hi = c["rtf_range"]
    spread = f"  ({lo:.0f}-{hi:.0f}x)" if c["runs"] > 1 else ""
    line = (f"{c['vehicles']:>8} {c['channel']:>9} | {a_rtf} | {c['startup_s']:>5.1f}s "
            f"{c['finish_s']:>5.1f}s {c['stepping_s']:>9.2f}s {c['rtf']:>8.0f}x {ratio} | "
            f"{c['cpu_us_per_vehicle_tick']:>12.0f} {c['cpu_s_per_vehicle_s'] * 1e3:>7.2f}ms | {rss:>9} | "
            f"{pdr:>5}{spread}")
    if "ros2" in c:
        line += (f"\n{'':>8} {'+ ros2':>9} | {'':>10} | {'':>6} {'':>6} {c['ros2']['stepping_s']:>9.2f}s "
                 f"{c['ros2']['rtf']:>8.0f}x (RTF with --ros2 / without: {c['ros2']['rtf'] / c['rtf']:.2f})")
    return line


def bench_command(args: argparse.Namespace) -> int:
    """Run every benchmark case; print a table, or with `--json` a list of one object per case."""
    python = str(args.python) if args.python else sys.executable
    # Build the FMUs (the interpreter under test's) before anything is timed.
    try:
        subprocess.run([python, "-c", "from auvform.vehicle import fmu_path; fmu_path('Remus100')"],
                       check=True)
    except OSError as exc:
        raise ConfigError("--python", f"cannot run {python}: {exc.strerror or exc}") from None
    except subprocess.CalledProcessError as exc:
        raise ConfigError("--python", f"{python} could not build the FMUs (exit code {exc.returncode}; its "
                          "output above): is auvform installed for it?") from None
    cases = args.cases if args.cases else list(DEFAULT_CASES)
    if not args.json:
        lengths = sorted({case_duration(f, args.duration, args.quick) for f, _ in cases})
        print(f"machine: {os.cpu_count()} cores, {_cpu_name()}; {python}; REMUS 100, 10 Hz control; "
              f"missions of {' and '.join(f'{d:g} s' for d in lengths)}")
        print(_HEADER)
        print("-" * len(_HEADER))
    results = []
    with tempfile.TemporaryDirectory(prefix="auvsim-bench-") as tmp:
        for n_followers, channel in cases:
            duration = case_duration(n_followers, args.duration, args.quick)
            case = bench_case(n_followers, channel, duration, Path(tmp), python, args.repeat,
                              inproc=not args.no_inproc, ros2=args.ros2)
            results.append(case)
            if not args.json:
                print(_row(case), flush=True)
    if args.json:
        print(json.dumps(results, indent=1))
        return 0
    if args.repeat > 1:
        print(f"zenoh columns: the median of {args.repeat} runs (range of RTF in brackets); RSS: the "
              "largest of all runs.")
    print("start: from `auvsim run` to the first grant (router, recorder, mission service, agents: Python "
          "imports and FMU loading); end: from the last grant to its exit (the recorder finishing the log, "
          "the summary); RTF: simulated time / stepping wall time; CPU: every process of the "
          "run during stepping, per vehicle-tick and per simulated vehicle-second; PDR: the formation "
          "links'.")
    return 0


def _cpu_name() -> str:
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return "unknown CPU"
