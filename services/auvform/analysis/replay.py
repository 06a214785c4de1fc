"""Replayed vehicles: the track of a `replay:` vehicle, from one of our run logs or a ROS 2 bag, as a
`ReplayVehicle` for the agent; and `make_vehicle`, which the run's processes call for every vehicle.

From our own log the vehicle's truth rows are replayed as they are (every state field), so replaying
a run's vehicle from its own log gives its states bit for bit. From a bag the track's first sample is
the mission's t = 0; its NED pose is replayed, and what a pose topic does not carry is derived:
body velocities from the differences of the positions (rotated by the heading), the yaw rate from
those of the heading; roll and pitch where the topic has no orientation (NavSatFix), the roll and
pitch rates and the actuators are zero.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from auvform.config.schema import Mission, ReplaySpec, VehicleSpec
from auvform.errors import AuvsimError, ConfigError
from auvform.vehicle.replay import STATE_FIELDS, ReplayVehicle


def make_vehicle(spec: VehicleSpec, *, clock: bool = False) -> Any:
    """The vehicle of `spec`: its replayed track if it has `replay:`, else its model (`clock`: see
    `factory.make_vehicle`)."""
    if spec.replay is None:
        from auvform.onboard import factory

        return factory.make_vehicle(spec, clock=clock)
    return replay_vehicle(spec.replay, f"vehicles[{spec.id}].replay")


def check_replays(mission: Mission) -> None:
    """Load every replayed track of `mission` once, so that a log without the named track is a
    ConfigError before a run creates anything (rather than an agent failing inside it)."""
    for spec in mission.vehicles:
        if spec.replay is not None:
            where = f"vehicles[{spec.id}].replay"
            try:
                replay_vehicle(spec.replay, where)
            except ConfigError:
                raise
            except AuvsimError as exc:  # the log itself is unusable: name the field that named it
                raise ConfigError(f"{where}.log", str(exc)) from None


def replay_vehicle(replay: ReplaySpec, where: str) -> ReplayVehicle:
    """A ReplayVehicle of a replay spec (ConfigError naming `where` if the log lacks the track)."""
    path = Path(replay.log)
    if replay.vehicle is not None:
        from auvform.analysis.load import load_run

        run = load_run(path)
        if replay.vehicle not in run.truth or len(run.truth[replay.vehicle]) < 2:
            raise ConfigError(f"{where}.vehicle", f"{path} has no track of {replay.vehicle!r} "
                              f"(it has {', '.join(v for v in run.truth) or 'none'})")
        rows = run.truth[replay.vehicle]
        return ReplayVehicle(rows["t"], np.column_stack([rows[f] for f in STATE_FIELDS]))
    from auvform.analysis.bag import read_bag_tracks
    from auvform.ros.bags import TopicError

    assert replay.track is not None
    try:
        who = "the replayed vehicle"  # how the bag's errors name whose track it is
        track = read_bag_tracks(path, {who: replay.track})[0][who]
    except TopicError as exc:
        raise ConfigError(f"{where}.track", str(exc)) from None
    t = (track.t_ns - track.t_ns[0]) / 1e9
    return ReplayVehicle(t, bag_states(t, track.values))


def bag_states(t: np.ndarray, values: dict[str, np.ndarray]) -> np.ndarray:
    """STATE_FIELDS columns of a bag track (module docstring for what is derived)."""
    x, y, z, psi = values["x"], values["y"], values["z"], np.unwrap(values["psi"])
    vx, vy, vz = np.gradient(x, t), np.gradient(y, t), np.gradient(z, t)
    derived = {
        "u": vx * np.cos(psi) + vy * np.sin(psi), "v": -vx * np.sin(psi) + vy * np.cos(psi), "w": vz,
        "r": np.gradient(psi, t),
    }
    columns = []
    for name in STATE_FIELDS:
        given = values.get(name)
        if given is not None and np.isfinite(given).all():
            columns.append(given)
        else:
            columns.append(derived.get(name, np.zeros(len(t))))
    return np.column_stack(columns)
