"""`auvsim tune`: parameters, references, the Optuna search, its stored study and resumption."""

from __future__ import annotations

import json
import math
import subprocess
import sys
from pathlib import Path

import pytest

from auvform.config.loader import load_mission, resolved_config
from auvform.errors import ConfigError
from auvform.experiments.tune import parse_param, resolved_value


def test_param_shorthand_and_bounds() -> None:
    p = parse_param("controller.kv=0.2:5")
    assert (p.path, p.lower, p.upper) == ("vehicles.role=follower.controller.kv", 0.2, 5.0)
    assert parse_param("vehicles.f1.controller.kw=1:40").path == "vehicles.f1.controller.kw"
    for bad in ("controller.kv=5:1", "controller.kv=1", "controller.kv=a:b"):
        with pytest.raises(ConfigError):
            parse_param(bad)


def test_reference_values_come_from_the_mission(missions_dir: Path) -> None:
    data = resolved_config(load_mission(missions_dir / "formation_change_acoustic.yaml"))
    assert resolved_value(data, "vehicles.role=follower.controller.kv") == 1.0
    assert resolved_value(data, "vehicles.role=follower.controller.horizon_s") == 5.0
    assert resolved_value(data, "vehicles.f3.formation.l_d") == 20.0
    assert resolved_value(data, "vehicles.role=follower.controller.nothing") is None


def test_tune_end_to_end_on_a_short_mission(missions_dir: Path, tmp_path: Path) -> None:
    argv = [sys.executable, "-m", "auvform.cli", "tune", str(missions_dir / "paper" / "straight_1m.yaml"),
            "--param", "controller.kv=0.5:3", "--param", "controller.kw=2:30", "--budget", "5",
            "--set", "timing.duration_s=10", "--jobs", "2", "--out", str(tmp_path / "tune"), "--json"]
    res = subprocess.run(argv, capture_output=True, text=True, timeout=120)
    assert res.returncode == 0, res.stderr
    d = json.loads(res.stdout)
    assert [p["reference"] for p in d["params"]] == [1.0, 10.0]  # the paper's gains, from the file
    assert d["evaluations"] <= 5 and d["trials"] == 5 and d["runs_failed"] == 0
    for p in d["params"]:
        assert p["lower"] <= p["optimum"] <= p["upper"]
    # The reference is inside the bounds and evaluated first, so the optimum cannot be worse.
    assert d["optimum_metric"] <= d["reference_metric"]
    ref, opt = d["reference_metric"], d["optimum_metric"]
    assert d["relative_gain"] == pytest.approx((ref - opt) / ref)
    assert (tmp_path / "tune" / "evaluations.csv").read_text().count("\n") == d["evaluations"] + 1
    # A second call loads the stored study: no trial and no run again.
    again = subprocess.run(argv, capture_output=True, text=True, timeout=120)
    assert again.returncode == 0, again.stderr
    d2 = json.loads(again.stdout)
    assert d2["runs_started"] == 0 and d2["trials"] == 5 and d2["optimum_metric"] == d["optimum_metric"]
    assert math.isfinite(d2["reference_metric"])
    # A larger budget goes on from there: only the new trials run.
    more = subprocess.run([*argv[:argv.index("--budget") + 1], "7", *argv[argv.index("--budget") + 2:]],
                          capture_output=True, text=True, timeout=120)
    assert more.returncode == 0, more.stderr
    d3 = json.loads(more.stdout)
    assert d3["trials"] == 7 and 1 <= d3["runs_started"] <= 2
    assert d3["optimum_metric"] <= d["optimum_metric"]


@pytest.mark.parametrize("sampler", ["tpe", "cmaes"])
def test_the_same_sampler_seed_gives_the_same_trials(missions_dir: Path, tmp_path: Path,
                                                     sampler: str) -> None:
    def tune_into(out: Path, seed: int) -> str:
        argv = [sys.executable, "-m", "auvform.cli", "tune", str(missions_dir / "paper" / "straight_1m.yaml"),
                "--param", "controller.kv=0.5:3", "--budget", "4", "--set", "timing.duration_s=6",
                "--jobs", "2", "--sampler", sampler, "--sampler-seed", str(seed), "--out", str(out)]
        res = subprocess.run(argv, capture_output=True, text=True, timeout=120)
        assert res.returncode == 0, res.stderr
        return (out / "evaluations.csv").read_text()

    a, b = tune_into(tmp_path / "a", 3), tune_into(tmp_path / "b", 3)
    assert a == b
    values = [float(line.split(",")[0]) for line in a.splitlines()[1:]]
    assert values[0] == 1.0 and len(values) >= 2 and all(0.5 <= v <= 3 for v in values)


def test_a_trial_cut_short_is_finished_on_the_next_call(missions_dir: Path, tmp_path: Path) -> None:
    import optuna
    from optuna.distributions import FloatDistribution
    from optuna.storages import JournalStorage
    from optuna.storages.journal import JournalFileBackend
    from optuna.trial import TrialState

    from auvform.experiments.tune import STUDY_FILE, tune

    scenario = missions_dir / "paper" / "straight_1m.yaml"
    params = [parse_param("controller.kv=0.5:3")]
    kwargs = {"out": tmp_path, "base_overrides": ["timing.duration_s=6"], "jobs": 2}
    first = tune([scenario], params, budget=3, **kwargs)
    assert first.trials == 3 and first.objective.runs_started == 3
    # What Ctrl-C during a trial leaves in the journal: a trial asked, never told.
    storage = JournalStorage(JournalFileBackend(str(tmp_path / STUDY_FILE)))
    (summary,) = optuna.get_all_study_summaries(storage)
    study = optuna.load_study(study_name=summary.study_name, storage=storage)
    cut = study.ask({"controller.kv": FloatDistribution(0.5, 3.0)})
    point = round(cut.params["controller.kv"], 4)
    second = tune([scenario], params, budget=4, **kwargs)
    assert second.trials == 4 and second.objective.runs_started == 1  # the cut trial's run, nothing else
    trials = optuna.load_study(study_name=summary.study_name, storage=storage).trials
    assert trials[cut.number].state == TrialState.FAIL
    told = [t.params["controller.kv"] for t in trials if t.state == TrialState.COMPLETE]
    assert round(told[-1], 4) == point
    assert (point,) in second.objective.evaluations


def test_nelder_mead_starts_at_the_reference_and_resumes_its_walk_exactly(missions_dir: Path,
                                                                        tmp_path: Path) -> None:
    def tune_into(out: Path, budget: int, seed: int = 0) -> tuple[dict, str]:
        argv = [sys.executable, "-m", "auvform.cli", "tune", str(missions_dir / "paper" / "straight_1m.yaml"),
                "--param", "controller.kv=0.5:3", "--param", "controller.kw=2:30", "--budget", str(budget),
                "--set", "timing.duration_s=6", "--jobs", "2", "--sampler", "nelder-mead",
                "--sampler-seed", str(seed), "--out", str(out), "--json"]
        res = subprocess.run(argv, capture_output=True, text=True, timeout=120)
        assert res.returncode == 0, res.stderr
        return json.loads(res.stdout), (out / "evaluations.csv").read_text()

    first, csv_first = tune_into(tmp_path / "a", 5)
    assert first["trials"] == 5 and first["runs_started"] == 5
    rows = [[float(v) for v in line.split(",")[:2]] for line in csv_first.splitlines()[1:]]
    # The reference, then the initial simplex 0.2 of each range away from it.
    assert rows[:3] == [[1.0, 10.0], [1.5, 10.0], [1.0, 15.6]]
    assert first["optimum_metric"] <= first["reference_metric"]
    # Resumed to a larger budget (under another seed: the search has none), the walk goes on where it
    # stopped: only the new points run, and the points are those of one uninterrupted search.
    more, csv_more = tune_into(tmp_path / "a", 8, seed=5)
    assert more["trials"] == 8 and more["runs_started"] == 3
    _, csv_whole = tune_into(tmp_path / "b", 8)
    assert csv_more == csv_whole and csv_more.startswith(csv_first)


def test_a_journal_torn_mid_line_is_repaired_and_the_search_resumes(missions_dir: Path,
                                                                    tmp_path: Path) -> None:
    out = tmp_path / "tune"
    argv = [sys.executable, "-m", "auvform.cli", "tune", str(missions_dir / "paper" / "straight_1m.yaml"),
            "--param", "controller.kv=0.5:3", "--set", "timing.duration_s=4", "--jobs", "2", "--out",
            str(out), "--json", "--budget"]
    first = subprocess.run([*argv, "3"], capture_output=True, text=True, timeout=120)
    assert first.returncode == 0, first.stderr
    journal = out / "study.journal"
    whole = journal.read_bytes()
    assert whole.endswith(b"\n")
    journal.write_bytes(whole[:-40])  # a write cut short in the middle of the last operation
    again = subprocess.run([*argv, "4"], capture_output=True, text=True, timeout=120)
    assert again.returncode == 0, again.stderr
    last = whole[:-1].rsplit(b"\n", 1)[1]
    assert f"dropped a torn last line ({len(last) - 39} bytes)" in again.stderr
    assert json.loads(again.stdout)["trials"] == 4
    lines = journal.read_bytes().split(b"\n")
    assert lines[-1] == b"" and all(isinstance(json.loads(line), dict) for line in lines[:-1])
    # A journal damaged in the middle (not a torn tail) is one line naming the file, exit 2.
    damaged = whole.split(b"\n")
    damaged[1] = b'{"op_code": 6, "trial'
    journal.write_bytes(b"\n".join(damaged))
    broken = subprocess.run([*argv, "5"], capture_output=True, text=True, timeout=120)
    assert broken.returncode == 2
    assert broken.stderr.splitlines()[-1].startswith(f"auvsim tune: error: {journal}: the stored study is "
                                                     "damaged")
    assert "Traceback" not in broken.stderr


@pytest.mark.parametrize("seed", ["-1", "4294967296"])
def test_a_sampler_seed_out_of_range_is_refused_before_anything_is_written(missions_dir: Path, tmp_path: Path,
                                                                          seed: str) -> None:
    out = tmp_path / "tune"
    res = subprocess.run([sys.executable, "-m", "auvform.cli", "tune",
                          str(missions_dir / "paper" / "straight_1m.yaml"), "--param", "controller.kv=0.5:3",
                          "--out", str(out), "--sampler-seed", seed], capture_output=True, text=True,
                         timeout=120)
    assert res.returncode == 2 and "Traceback" not in res.stderr, res.stderr
    assert res.stderr.splitlines()[-1] == ("auvsim tune: error: argument --sampler-seed: must be a whole "
                                           f"number in 0..4294967295 (got {seed!r})")
    assert not out.exists()
