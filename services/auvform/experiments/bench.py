"""`auvsim bench`: co-simulation throughput, `inproc` against `zenoh` lockstep, and agent memory.

For 1 leader + 2 followers and 1 leader + 15 followers (REMUS 100, 10 Hz control, line abreast), with
a perfect channel and with a realistic one (TDMA cycle 4 s, 5 kbit/s PSK modems), it runs the mission
both ways and prints wall time, the real-time factor of the stepping phase (start-up reported
apart), and the peak RSS of each agent process, sampled from outside it (psutil).
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import psutil
import yaml

from auvform.config.loader import mission_from_data
from auvform.in_process import run_inproc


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
    tdma = {"slot_s": 4.0 / n, "guard_s": min(0.05, 1.0 / n)}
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


def _stepping_seconds(mcap: Path) -> float | None:
    from auvform.analysis.load import load_run
    from auvform.messages import EventKind

    ends = [ev for ev in load_run(mcap).mission_events if ev.kind is EventKind.MISSION_END]
    return ends[-1].stepping_s if ends else None


def _run_case(raw: dict, transport: str, workdir: Path, extra: tuple[str, ...] = ()) -> dict:
    mission_path = workdir / f"{raw['name']}.yaml"
    mission_path.write_text(yaml.safe_dump(raw))
    out = workdir / f"{raw['name']}-{transport}{''.join(extra)}"
    out.mkdir(parents=True, exist_ok=True)
    duration = raw["timing"]["duration_s"]
    started = time.monotonic()
    if transport == "inproc":
        mission = mission_from_data(raw)
        stepping: list[float] = []

        def progress(t: float) -> None:
            if not stepping:
                stepping.append(time.monotonic())

        run_inproc(mission, out / "run.mcap", mission_path=mission_path, progress=progress)
        wall = time.monotonic() - started
        step_s = time.monotonic() - stepping[0] if stepping else wall
        return {"wall_s": wall, "stepping_s": step_s, "rtf": duration / step_s, "rss_mb": []}
    # --force: --repeat reruns a case in the same folder.
    with (out / "run.log").open("w+") as log:
        proc = subprocess.Popen([sys.executable, "-m", "auvform.cli", "run", str(mission_path), "--out",
                                 str(out), "--quiet", "--force", *extra], stdout=subprocess.DEVNULL,
                                stderr=log)
        peaks = _agent_peak_rss(proc)
        wall = time.monotonic() - started
        if proc.returncode != 0:
            log.seek(0)
            raise RuntimeError(f"benchmark run failed: {log.read()[-2000:]}")
    step_s = _stepping_seconds(out / "run.mcap") or wall
    return {"wall_s": wall, "stepping_s": step_s, "rtf": duration / step_s,
            "rss_mb": [b / 2**20 for b in peaks.values()]}


RSS_SAMPLE_S = 0.1


def _agent_peak_rss(proc: subprocess.Popen, timeout_s: float = 1800.0) -> dict[int, int]:
    """Wait for `auvsim run` to end, sampling the RSS of its agent processes; the largest seen per
    agent (bytes), by PID. An agent's memory grows while it starts and then holds, so samples every
    RSS_SAMPLE_S find its peak."""
    launcher = psutil.Process(proc.pid)
    peaks: dict[int, int] = {}
    deadline = time.monotonic() + timeout_s
    while proc.poll() is None:
        if time.monotonic() > deadline:
            proc.kill()
            proc.wait()
            raise RuntimeError("benchmark run did not finish")
        for child in launcher.children():
            try:
                if child.cmdline()[3:4] == ["agent"]:  # python -m auvform.cli agent ...
                    peaks[child.pid] = max(peaks.get(child.pid, 0), child.memory_info().rss)
            except psutil.Error:  # it has just ended
                continue
        time.sleep(RSS_SAMPLE_S)
    return peaks


def bench_command(args: argparse.Namespace) -> int:
    """Run every benchmark case and print a table."""
    from auvform.vehicle import fmu_path

    fmu_path("Remus100")
    duration = 60.0 if args.quick else args.duration
    print(f"machine: {os.cpu_count()} cores, {_cpu_name()}; Python {sys.version.split()[0]}; "
          f"{duration:g} s missions, REMUS 100, 10 Hz control")
    header = (f"{'vehicles':>8} {'channel':>9} | {'inproc wall':>11} {'inproc RTF':>10} | {'zenoh wall':>10} "
              f"{'zenoh step':>10} {'zenoh RTF':>9} {'zenoh/inproc':>12} | {'agent RSS max':>13}")
    print(header)
    print("-" * len(header))
    with tempfile.TemporaryDirectory(prefix="auvsim-bench-") as tmp:
        for n_followers in (2, 15):
            for channel in ("perfect", "tdma4s", "physical"):
                raw = bench_mission(n_followers, channel, duration)
                a = _run_case(raw, "inproc", Path(tmp))
                runs, ros2_runs = [], []
                for _ in range(args.repeat):  # alternating, so that both see the same machine load
                    runs.append(_run_case(raw, "zenoh", Path(tmp)))
                    if args.ros2:
                        ros2_runs.append(_run_case(raw, "zenoh", Path(tmp), ("--ros2",)))
                runs.sort(key=lambda r: r["stepping_s"])
                b = runs[len(runs) // 2]  # the median run by stepping time
                rss_all = [mb for r in runs for mb in r["rss_mb"]]
                rss = f"{max(rss_all):.0f} MB" if rss_all else "n/a"
                spread = f"  ({runs[-1]['rtf']:.0f}-{runs[0]['rtf']:.0f}x)" if len(runs) > 1 else ""
                print(f"{n_followers + 1:>8} {channel:>9} | {a['wall_s']:>10.2f}s {a['rtf']:>9.0f}x | "
                      f"{b['wall_s']:>9.2f}s {b['stepping_s']:>9.2f}s {b['rtf']:>8.0f}x "
                      f"{b['rtf'] / a['rtf']:>12.2f} | {rss:>13}{spread}", flush=True)
                if ros2_runs:
                    c = sorted(ros2_runs, key=lambda r: r["stepping_s"])[len(ros2_runs) // 2]
                    print(f"{'':>8} {'+ ros2':>9} | {'':>11} {'':>10} | {c['wall_s']:>9.2f}s "
                          f"{c['stepping_s']:>9.2f}s {c['rtf']:>8.0f}x {c['rtf'] / b['rtf']:>12.2f} "
                          "(RTF with --ros2 / without)", flush=True)
    if args.repeat > 1:
        print(f"zenoh columns: the median of {args.repeat} runs by stepping time (range of RTF in "
              "brackets); RSS: the largest of all runs.")
    print("zenoh wall includes start-up (router, recorder, mission, agents: Python imports and FMU loading) "
          "and shutdown; RTF is simulated time / stepping wall time.")
    return 0


def _cpu_name() -> str:
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return "unknown CPU"
