"""`auvsim check-fmu`: does an FMU behave like a vehicle the formation can fly, before a long run?

In the spirit of fmpy's `validate` and gymnasium's environment checker: the archive and model
description are read and validated, the mapping is resolved, the FMU is instantiated and stepped at the
control period, two runs with the same inputs must agree, a saved state must restore (where the FMU
declares it can), and open-loop probes (hold a speed and a depth; hold a turn) report the speed
reached, the depth held, and the steady yaw rate and turn radius. Each finding is one line; an FMU
can fly when no finding is a failure.
"""

from __future__ import annotations

import dataclasses
import itertools
import math
from collections.abc import Mapping, Sequence
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Literal

from auvform.errors import AuvsimError, ConfigError
from auvform.vehicle.mapping import ResolvedModel, read_description, resolve_model
from auvform.vehicle.model_spec import ModelMapping

Level = Literal["ok", "warn", "fail"]

PROBE_DEPTH_M = 5.0
SPEED_PROBE_S = 60.0
TURN_PROBE_S = 120.0
# A vehicle asked for cruise speed that covers less than this in the speed probe does not move.
MIN_TRAVEL_M = 1.0


@dataclass(frozen=True)
class Finding:
    """One result of the check: its level, what was checked, and what was found."""

    level: Level
    check: str
    message: str

    def line(self) -> str:
        """The finding as one line of text."""
        return f"{self.level.upper():4} {self.check}: {self.message}"


@dataclass(frozen=True)
class ProbeInputs:
    """The open-loop commands of the probes (NED, SI)."""

    speed: float = 1.0
    yaw_rate: float = 0.05
    depth: float = PROBE_DEPTH_M


def can_fly(findings: Sequence[Finding]) -> bool:
    """Whether no finding is a failure."""
    return all(f.level != "fail" for f in findings)


def findings_json(path: Path, findings: Sequence[Finding]) -> dict[str, object]:
    """The findings as data for `--json`."""
    return {"fmu": str(path), "can_fly": can_fly(findings), "findings": [asdict(f) for f in findings]}


def _fly(model: ResolvedModel, parameters: Mapping[str, float], dt: float, duration: float,
         command: tuple[float, float, float], *, save_at: float | None = None
         ) -> tuple[list[tuple[float, ...]], list[dict[str, float]], bool | None]:
    """Fly the probe; returns the NED states per tick, raw role values and (if asked) a state check."""
    from auvform.vehicle.mapped import MappedVehicle

    states, raws = [], []
    restore_ok: bool | None = None
    with MappedVehicle(model, parameters, initial={"x": 0.0, "y": 0.0, "z": 0.0, "psi": 0.0, "u": 0.0},
                       instance_name="check-fmu") as vehicle:
        n = round(duration / dt)
        saved = None
        for k in range(n):
            if save_at is not None and saved is None and k * dt >= save_at:
                saved = (vehicle.get_state(), k)
            vehicle.set_inputs(*command)
            vehicle.step(dt)
            states.append(vehicle.ned_state())
            raws.append(vehicle.role_values())
        if saved is not None:
            state, k0 = saved
            vehicle.set_state(state)
            again = []
            for _ in range(k0, n):
                vehicle.set_inputs(*command)
                vehicle.step(dt)
                again.append(vehicle.ned_state())
            restore_ok = again == states[k0:]
    return states, raws, restore_ok


def check_fmu(path: Path, mapping: ModelMapping | None = None, parameters: Mapping[str, float] = {},
              dt: float = 0.1, probe: ProbeInputs = ProbeInputs()) -> list[Finding]:
    """Check the FMU at `path` with `mapping` (roles by name, SI, NED when None); see the module doc."""
    from fmpy.validation import validate_fmu

    findings: list[Finding] = []
    mapping = ModelMapping(fmu=str(path)) if mapping is None else dataclasses.replace(
        mapping, fmu=str(path), builtin=None)
    try:
        md = read_description(path, "fmu")
    except ConfigError as exc:
        return [Finding("fail", "archive", exc.detail)]
    kinds = [k for k, v in (("co-simulation", md.coSimulation), ("model exchange", md.modelExchange)) if v]
    findings.append(Finding("ok", "archive", f"FMI {md.fmiVersion} {md.modelName!r}, "
                            f"{' and '.join(kinds) or 'no interface'}"))
    try:
        problems = validate_fmu(str(path))
    except Exception as exc:  # fmpy's validator raises on descriptions it cannot even parse
        problems = [str(exc)]
    for problem in problems:
        findings.append(Finding("warn", "description", problem))
    if not problems:
        findings.append(Finding("ok", "description", "fmpy's validation finds no problem"))
    try:
        model = resolve_model(mapping, parameters=parameters)
    except ConfigError as exc:
        findings.append(Finding("fail", "mapping", f"{exc.field}: {exc.detail}"))
        return findings
    roles = ", ".join(f"{r}={v}" for r, v in {**model.inputs, **model.outputs}.items())
    findings.append(Finding("ok", "mapping", f"{model.frame}; {roles}"))

    straight = (probe.speed, 0.0, probe.depth)
    interface = md.coSimulation if md.coSimulation is not None else md.modelExchange
    declares_state = bool(getattr(interface, "canGetAndSetFMUstate", False))
    try:
        first, raw, restored = _fly(model, parameters, dt, SPEED_PROBE_S, straight,
                                    save_at=SPEED_PROBE_S / 2 if declares_state else None)
        second, _, _ = _fly(model, parameters, dt, SPEED_PROBE_S, straight)
    except (AuvsimError, Exception) as exc:  # any FMU failure is a finding, not a crash
        findings.append(Finding("fail", "step", f"instantiate and step at {dt:g} s: {exc}"))
        return findings
    findings.append(Finding("ok", "step", f"{len(first)} steps of {dt:g} s"))
    finite = all(math.isfinite(v) for s in first for v in s)
    if not finite:
        findings.append(Finding("fail", "outputs", "some outputs are not finite (NaN or infinite)"))
        return findings
    findings.append(Finding("ok" if first == second else "fail", "determinism",
                            "two runs with the same inputs give the same outputs" if first == second
                            else "two runs with the same inputs differ"))
    if restored is None:
        findings.append(Finding("ok", "state", "the FMU does not declare state save and restore (not tried)"))
    else:
        findings.append(Finding("ok" if restored else "fail", "state",
                                "a saved state restores to the same trajectory" if restored
                                else "after restoring a saved state the trajectory differs"))

    end = first[-1]
    travel = math.hypot(end[0] - first[0][0], end[1] - first[0][1])
    if travel < MIN_TRAVEL_M:
        findings.append(Finding("fail", "speed probe", f"asked for {probe.speed:g} m/s for "
                                f"{SPEED_PROBE_S:g} s the vehicle moved {travel:.3g} m: it does not move"))
        return findings
    findings.append(Finding("ok", "speed probe", f"u_ref {probe.speed:g} m/s: reached {end[6]:.3f} m/s, "
                            f"{travel:.1f} m in {SPEED_PROBE_S:g} s"))
    depth_error = end[2] - probe.depth
    findings.append(Finding("ok" if abs(depth_error) < 0.5 else "warn", "depth probe",
                            f"z_ref {probe.depth:g} m: at {end[2]:.2f} m after {SPEED_PROBE_S:g} s"))
    try:
        turn, turn_raw, _ = _fly(model, parameters, dt, TURN_PROBE_S,
                                 (probe.speed, probe.yaw_rate, probe.depth))
    except Exception as exc:
        findings.append(Finding("fail", "turn probe", str(exc)))
        return findings
    findings.append(_turn_finding(turn, dt, probe))
    findings.extend(_unit_warnings(model, [*raw, *turn_raw]))
    return findings


def _turn_finding(turn: Sequence[tuple[float, ...]], dt: float, probe: ProbeInputs) -> Finding:
    """Steady yaw rate and radius over the last quarter of the turn probe."""
    n = max(len(turn) // 4, 2)
    tail = turn[-n:]
    heading_change = 0.0
    for a, b in itertools.pairwise(tail):
        heading_change += math.remainder(b[5] - a[5], 2.0 * math.pi)
    span = (len(tail) - 1) * dt
    rate = heading_change / span
    distance = sum(math.hypot(b[0] - a[0], b[1] - a[1]) for a, b in itertools.pairwise(tail))
    if abs(rate) < 1e-6:
        return Finding("warn", "turn probe", f"r_ref {probe.yaw_rate:g} rad/s: the vehicle does not turn")
    radius = distance / abs(heading_change)
    level: Level = "ok"
    note = ""
    if rate * probe.yaw_rate < 0:
        level, note = "warn", " (turns the other way: check frame and the sign of r)"
    ratio = abs(rate / probe.yaw_rate)
    if abs(ratio * math.pi / 180.0 - 1.0) < 0.2 or abs(ratio * 180.0 / math.pi - 1.0) < 0.2:
        level, note = "warn", " (off by a degree-radian factor: check units)"
    return Finding(level, "turn probe", f"r_ref {probe.yaw_rate:g} rad/s: steady yaw rate "
                   f"{rate:.4f} rad/s, turn radius {radius:.1f} m{note}")


def _unit_warnings(model: ResolvedModel, raw: Sequence[Mapping[str, float]]) -> list[Finding]:
    """Angles declared in radians that leave [-2 pi, 2 pi] were probably degrees."""
    out = []
    for role in ("phi", "theta", "psi"):
        name = model.outputs.get(role)
        if name is None:
            continue
        worst = max(abs(r[role]) for r in raw)
        if model.scale[name] == 1.0 and worst > 2.0 * math.pi + 1e-9:
            out.append(Finding("warn", "units", f"{name} ({role}) reaches {worst:.3g}, beyond 2 pi: "
                               "is it in degrees? (units: {" + name + ": deg})"))
    return out
