"""Process-test fixtures: a shipped mission, shortened, run over Zenoh and in-process and compared."""

from __future__ import annotations

import shutil
from collections.abc import Callable
from pathlib import Path

import pytest

# formation_change_acoustic.yaml in 30 s, both its inflection points kept.
SHORT = ["--set", "timing.duration_s=30", "--set", "inflection_points.0.at.t=10",
         "--set", "inflection_points.1.at.t=20"]


@pytest.fixture
def zenoh_matches_inproc(missions_dir: Path, tmp_path: Path, auvsim, processes_with,
                         payloads) -> Callable[..., dict[str, list[bytes]]]:
    """`zenoh_matches_inproc(*ARGS, zenoh_runs=1)`: formation_change_acoustic.yaml, shortened (SHORT)
    and with ARGS, run over Zenoh `zenoh_runs` times (into a, b, ... of this test's folder) and in-process
    (into c). Asserts every run succeeded and recorded the same payloads, and that no process of the
    runs is left; returns the payloads of the first Zenoh run."""

    def run(*args: str, zenoh_runs: int = 1) -> dict[str, list[bytes]]:
        mission = tmp_path / f"mission-{tmp_path.name}.yaml"
        shutil.copy(missions_dir / "formation_change_acoustic.yaml", mission)
        zenoh = "ab"[:zenoh_runs]
        results = [auvsim("run", str(mission), "--out", str(tmp_path / d), *SHORT, *args) for d in zenoh]
        results.append(auvsim("run", str(mission), "--out", str(tmp_path / "c"), "--transport", "inproc",
                              *SHORT, *args))
        for res in results:
            assert res.returncode == 0, res.stderr
        over_zenoh = [payloads(tmp_path / d / "run.mcap") for d in zenoh]
        inproc = payloads(tmp_path / "c" / "run.mcap")
        for p in over_zenoh:
            assert p == inproc
        assert processes_with(str(mission)) == []
        return over_zenoh[0]

    return run
