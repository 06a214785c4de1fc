"""A run whose recorder never gets some of a vehicle's telemetry says so, and `auvsim run` fails.

The run's router drops every telemetry sample of f1 on its way out (an access-control rule), as a link
that loses them would; f1's final report still says how many batches it published.
"""

from __future__ import annotations

import json
import shutil
import subprocess
import sys
from pathlib import Path

from auvform.analysis.load import load_run
from auvform.processes.router_process import spawn_router

# Everything is allowed but f1's telemetry leaving the router: as samples (put) and as the replies
# with which a recovering subscriber would ask its publisher's cache for them again.
DROP_F1_TELEMETRY = {
    "access_control": {
        "enabled": True,
        "default_permission": "allow",
        "rules": [{"id": "drop-f1-telemetry", "permission": "deny", "flows": ["egress"],
                   "messages": ["put", "reply"],
                   "key_exprs": ["auvsim/*/telemetry/f1", "auvsim/*/telemetry/f1/**"]}],
        "subjects": [{"id": "anyone"}],
        "policies": [{"rules": ["drop-f1-telemetry"], "subjects": ["anyone"]}],
    },
}


def test_telemetry_that_never_arrives_fails_the_run_naming_the_vehicle(
        missions_dir: Path, tmp_path: Path, processes_with) -> None:
    mission = tmp_path / f"mission-{tmp_path.name}.yaml"
    shutil.copy(missions_dir / "formation_change.yaml", mission)
    config = tmp_path / "router.json5"
    config.write_text(json.dumps(DROP_F1_TELEMETRY))
    router, endpoint = spawn_router(config_file=config)
    try:
        out = tmp_path / "run"
        run = subprocess.run(
            [sys.executable, "-m", "auvform.cli", "run", str(mission), "--out", str(out), "--quiet",
             "--connect", endpoint, "--set", "timing.duration_s=60", "--set", "inflection_points=[]"],
            capture_output=True, text=True, timeout=300)
    finally:
        router.terminate()
        router.wait(timeout=10)
    log = out / "run.mcap"
    assert run.returncode == 1, run.stderr
    rec = load_run(log)
    assert not rec.truncated
    # 60 s at 10 Hz in batches of telemetry_batch_ticks (200): truth, controller and modem rows.
    missing = rec.missing_telemetry
    assert list(missing) == ["f1"] and missing["f1"] >= 3, (missing, run.stderr)
    assert len(rec.truth.get("f1", ())) == 0
    assert all(len(rec.truth[vid]) == 600 for vid in rec.ids if vid != "f1")
    n = missing["f1"]
    assert f"[recorder] {n} telemetry batch(es) of f1 did not arrive" in run.stderr, run.stderr
    assert f"{log}: telemetry batches did not arrive ({n} of f1)" in run.stderr, run.stderr
    assert f"{n} telemetry batch(es) of f1 did not arrive: its rows are incomplete" in "\n".join(rec.warnings)
    assert processes_with(str(mission)) == []
