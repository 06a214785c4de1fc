"""`auvsim sweep`: grid, parallel runs, resumption, tables, plots, interruption; the statistics behind."""

from __future__ import annotations

import csv
import glob
import json
import math
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from auvform.analysis.metrics import METRIC_KEYS
from auvform.errors import ConfigError
from auvform.experiments.grid import axis_from_data, grid_points, parse_grid_option, run_id
from auvform.experiments.results import RUN_ITEMS, Metric, flatten_metrics, summarize
from auvform.experiments.stats import mean_ci, t_quantile

# formation_change.yaml cut to 20 s, over Micro-Modem PSK TDMA with jitter so that seeds differ.
SHORT = ["--set", "timing.duration_s=20", "--set", "inflection_points.0.at.t=8",
         "--set", "inflection_points.1.at.t=14", "--set", "channel=micromodem_psk",
         "--set", "channel.jitter_s=0.1"]
GRID = ["--grid", "channel.tdma.cycle_s=1,2", "--grid", "vehicles.role=follower.estimator.kind=paper,hold"]


def _rows(path: Path) -> list[dict[str, str]]:
    with open(path, newline="") as f:
        return list(csv.DictReader(f))


@pytest.fixture(scope="module")
def small_sweep(tmp_path_factory: pytest.TempPathFactory, missions_dir: Path,
                auvsim) -> tuple[Path, Path, str]:
    out = tmp_path_factory.mktemp("sweep") / "out"
    mission = missions_dir / "formation_change.yaml"
    res = auvsim("sweep", str(mission), *GRID, "--seeds", "2", "--jobs", "2", "--out", str(out),
                 "--transport", "inproc", *SHORT)
    assert res.returncode == 0, res.stderr
    return out, mission, res.stderr


def test_results_have_one_row_per_run_with_its_parameters_and_every_metric(small_sweep) -> None:
    out, _, stderr = small_sweep
    rows = _rows(out / "results.csv")
    assert len(rows) == 8
    kind = "vehicles.role=follower.estimator.kind"
    combos = {(r["channel.tdma.cycle_s"], r[kind], r["seed"]) for r in rows}
    assert combos == {(c, k, s) for c in ("1", "2") for k in ("paper", "hold") for s in ("1", "2")}
    assert len({r["run_id"] for r in rows}) == 8
    header = rows[0].keys()
    for key in METRIC_KEYS:
        for owner in ("mean", "f1", "f2", "f3"):
            assert f"{owner}.{key}" in header
    assert "run.packet_delivery_ratio" in header
    assert "8/8 runs finished (8 started, 0 already done), 0 failed" in stderr
    # Each row carries its own run's metrics, and the mean column is the mean over the followers.
    for r in rows:
        record = json.loads((out / "runs" / r["run_id"] / "metrics.json").read_text())
        f1 = record["metrics"]["followers"]["f1"]["rms_position_error_m"]
        assert float(r["f1.rms_position_error_m"]) == pytest.approx(f1, rel=1e-12)
        per = [float(r[f"{f}.rms_position_error_m"]) for f in ("f1", "f2", "f3")]
        assert float(r["mean.rms_position_error_m"]) == pytest.approx(sum(per) / 3)
        assert record["seed"] == int(r["seed"])


def test_the_parameters_reach_the_runs(small_sweep) -> None:
    out, _, _ = small_sweep
    rows = _rows(out / "results.csv")

    def mean_of(column: str, **where: str) -> float:
        values = [float(r[column]) for r in rows if all(r[k] == v for k, v in where.items())]
        return sum(values) / len(values)

    aoi = "mean.mean_age_of_information_s"
    assert mean_of(aoi, **{"channel.tdma.cycle_s": "2"}) > mean_of(aoi, **{"channel.tdma.cycle_s": "1"}) + 0.3
    rms = "mean.rms_position_error_m"
    kind = "vehicles.role=follower.estimator.kind"
    assert mean_of(rms, **{kind: "hold"}) != pytest.approx(mean_of(rms, **{kind: "paper"}), rel=1e-3)
    # Jitter is random: two seeds of a point give different runs.
    point = [r for r in rows if r["channel.tdma.cycle_s"] == "2" and r[kind] == "paper"]
    assert point[0][rms] != point[1][rms]


def test_summary_has_one_row_per_point_with_mean_and_interval(small_sweep) -> None:
    out, _, _ = small_sweep
    rows, summary = _rows(out / "results.csv"), _rows(out / "summary.csv")
    assert len(summary) == 4
    kind = "vehicles.role=follower.estimator.kind"
    for s in summary:
        members = [r for r in rows
                   if r["channel.tdma.cycle_s"] == s["channel.tdma.cycle_s"] and r[kind] == s[kind]]
        assert s["runs"] == "2" and len(members) == 2
        ci = mean_ci([float(r["mean.rms_position_error_m"]) for r in members])
        assert float(s["mean.rms_position_error_m.mean"]) == pytest.approx(ci.mean)
        assert float(s["mean.rms_position_error_m.ci95"]) == pytest.approx(ci.half_width)
        assert s["mean.rms_position_error_m.n"] == "2"


def test_plots_are_written(small_sweep) -> None:
    out, _, _ = small_sweep
    for name in ("lines.png", "heatmap.png"):
        data = (out / name).read_bytes()
        assert data[:8] == b"\x89PNG\r\n\x1a\n" and len(data) > 10_000


def test_a_rerun_starts_no_run(small_sweep, auvsim) -> None:
    out, mission, _ = small_sweep
    mcaps = sorted(glob.glob(str(out / "runs" / "*" / "run.mcap")))
    assert len(mcaps) == 8
    before = {p: os.stat(p).st_mtime_ns for p in mcaps}
    res = auvsim("sweep", str(mission), *GRID, "--seeds", "2", "--jobs", "2", "--out", str(out), *SHORT)
    assert res.returncode == 0, res.stderr
    assert "8/8 runs finished (0 started, 8 already done)" in res.stderr
    assert {p: os.stat(p).st_mtime_ns for p in mcaps} == before
    assert len(_rows(out / "results.csv")) == 8


def test_the_sweep_prints_a_table_of_what_it_found(small_sweep, auvsim) -> None:
    out, mission, _ = small_sweep
    res = auvsim("sweep", str(mission), *GRID, "--seeds", "2", "--jobs", "2", "--out", str(out), *SHORT)
    assert res.returncode == 0, res.stderr
    lines = res.stdout.splitlines()
    assert lines[0].split() == ["channel.tdma.cycle_s", "vehicles.role=follower.estimator.kind", "runs",
                                "mean.rms_position_error_m"]
    assert set(lines[1]) == {"-", " "}
    metric = "mean.rms_position_error_m"
    summary = _rows(out / "summary.csv")
    for line, s in zip(lines[2:6], summary, strict=True):
        mean, ci = float(s[f"{metric}.mean"]), float(s[f"{metric}.ci95"])
        assert line.split() == [s["channel.tdma.cycle_s"], s["vehicles.role=follower.estimator.kind"], "2",
                                f"{mean:.2f}", "±", f"{ci:.2g}"]
    best = min(summary, key=lambda r: float(r[f"{metric}.mean"]))
    assert lines[6:] == [f"lowest {metric}: {float(best[f'{metric}.mean']):.2f} at channel.tdma.cycle_s="
                         f"{best['channel.tdma.cycle_s']}, vehicles.role=follower.estimator.kind="
                         f"{best['vehicles.role=follower.estimator.kind']}"]


def test_thelines_title_says_what_is_drawn() -> None:
    from auvform.experiments.figures import lines_title

    m = Metric.parse("mean.overshoot_m")
    one = [{f"{m}.mean": v, f"{m}.ci95": None, f"{m}.n": 1} for v in (1.0, 2.0)]
    assert lines_title(one, m) == "One run per point (one seed: no confidence interval)"
    three = [{f"{m}.mean": 1.0, f"{m}.ci95": 0.1, f"{m}.n": 3}]
    assert lines_title(three, m) == "Mean over 3 seeds and its 95 % confidence interval"
    assert lines_title([*three, {f"{m}.mean": 1.0, f"{m}.ci95": 0.1, f"{m}.n": 2}], m) == (
        "Mean over up to 3 seeds and its 95 % confidence interval")


def test_a_changed_override_reruns_instead_of_reusing_stale_results(small_sweep, tmp_path: Path,
                                                                    auvsim) -> None:
    _, mission, _ = small_sweep
    copy = tmp_path / "copy"
    res = auvsim("sweep", str(mission), "--grid", "channel.tdma.cycle_s=1", "--out", str(copy), *SHORT)
    assert res.returncode == 0, res.stderr
    res = auvsim("sweep", str(mission), "--grid", "channel.tdma.cycle_s=1", "--out", str(copy), *SHORT,
                 "--set", "channel.jitter_s=0.05")
    assert res.returncode == 0, res.stderr
    assert "(1 started, 0 already done)" in res.stderr


@pytest.mark.parametrize("text", ["mean.rms_position_error_m", "f1.settling_time_s", "run.wall_s",
                                  "run.frames_dropped"])
def test_a_metric_is_parsed_once_and_names_its_column_as_written(text: str) -> None:
    metric = Metric.parse(text)
    metric.check(["f1", "f2"])
    assert str(metric) == f"{metric}" == text
    assert Metric.parse(str(metric)) == metric


@pytest.mark.parametrize("text", ["mean.nothing", "rms_position_error_m", ".rms_position_error_m",
                                  "run.rms_position_error_m", "mean.wall_s", "f9.settling_time_s"])
def test_a_metric_that_is_no_results_column_is_refused_with_the_column_forms(text: str) -> None:
    with pytest.raises(ConfigError) as err:
        Metric.parse(text).check(["f1", "f2"])
    assert str(err.value) == (f"--metric: not a results column (got {text!r}); use mean.<metric>, "
                              "<follower>.<metric> or run.<item> with a metric among "
                              f"{', '.join(METRIC_KEYS)} and an item among {', '.join(RUN_ITEMS)}")


def test_metric_labels_name_the_owner_and_the_unit() -> None:
    from auvform.experiments.figures import metric_label, metric_scale

    assert metric_label(Metric.parse("mean.rms_position_error_m")) == (
        "RMS position error (m), mean of followers")
    assert metric_label(Metric.parse("f1.overshoot_m")) == "f1: overshoot (m)"
    assert metric_label(Metric.parse("run.wall_s")) == "wall time (s)"
    assert metric_label(Metric.parse("run.frames_dropped")) == "frames dropped (whole run)"
    assert metric_scale(Metric.parse("f1.rms_bearing_error_rad")) == pytest.approx(180 / math.pi)
    assert metric_scale(Metric.parse("f1.rms_range_error_m")) == 1.0


def test_an_invalid_grid_point_is_reported_before_anything_starts(missions_dir: Path, tmp_path: Path,
                                                                  auvsim) -> None:
    mission = str(missions_dir / "formation_change.yaml")
    res = auvsim("sweep", mission, "--grid", "channel.tdma.cycle_s=1,0.9", "--out", str(tmp_path / "a"),
                 *SHORT)
    assert res.returncode == 2
    assert "channel.tdma.slot_s" in res.stderr and "channel.tdma.cycle_s=0.9" in res.stderr
    res = auvsim("sweep", mission, "--grid", "channel.tdma.cycle_z=1,2", "--out", str(tmp_path / "b"), *SHORT)
    assert res.returncode == 2 and "cycle_z" in res.stderr
    res = auvsim("sweep", mission, "--grid", "channel.tdma.cycle_s=1", "--metric", "mean.nothing",
                 "--out", str(tmp_path / "c"), *SHORT)
    assert res.returncode == 2 and "--metric" in res.stderr
    assert not any((tmp_path / d).exists() for d in ("a", "b", "c"))


def test_an_interrupted_sweep_leaves_no_orphan_and_loses_no_finished_run(missions_dir: Path, tmp_path: Path,
                                                                         processes_with) -> None:
    out = tmp_path / "interrupted"
    argv = [sys.executable, "-m", "auvform.cli", "sweep", str(missions_dir / "formation_change.yaml"),
            "--grid", "channel.tdma.cycle_s=1,2,3,4", "--seeds", "3", "--jobs", "2", "--out", str(out),
            "--set", "channel=micromodem_psk", "--set", "timing.duration_s=120",
            "--set", "inflection_points.1.at.t=110"]
    proc = subprocess.Popen(argv, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        deadline = time.monotonic() + 60
        while not glob.glob(str(out / "runs" / "*" / "metrics.json")):
            assert proc.poll() is None, proc.stderr.read() if proc.stderr else ""
            assert time.monotonic() < deadline, "no run finished within 60 s"
            time.sleep(0.05)
        assert processes_with(str(out)), "a run should still be going"
        proc.send_signal(signal.SIGINT)
        _, stderr = proc.communicate(timeout=60)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == 130, stderr
    assert processes_with(str(out)) == []
    finished = {Path(p).parent.name: json.loads(Path(p).read_text())
                for p in glob.glob(str(out / "runs" / "*" / "metrics.json"))}
    assert 1 <= len(finished) < 12
    rows = _rows(out / "results.csv")
    assert {r["run_id"] for r in rows} == set(finished)
    for r in rows:
        assert float(r["mean.rms_position_error_m"]) == pytest.approx(
            flatten_metrics(finished[r["run_id"]])["mean.rms_position_error_m"])


# --- pure parts ------------------------------------------------------------------------------------


def test_t_quantiles_match_the_tables() -> None:
    table = {1: 12.7062, 2: 4.3027, 3: 3.1824, 4: 2.7764, 5: 2.5706, 9: 2.2622, 10: 2.2281, 30: 2.0423}
    for df, expected in table.items():
        assert t_quantile(0.975, df) == pytest.approx(expected, abs=1e-4)
    assert t_quantile(0.995, 3) == pytest.approx(5.8409, abs=1e-4)
    assert t_quantile(0.05, 7) == pytest.approx(-1.8946, abs=1e-4)
    assert t_quantile(0.975, 1e6) == pytest.approx(1.95996, abs=1e-4)  # the normal limit


def test_mean_ci_of_known_samples() -> None:
    ci = mean_ci([1, 2, 3, 4, 5])
    # sd = sqrt(2.5), se = sd / sqrt(5), t(0.975, 4) = 2.776445
    assert ci.mean == 3.0 and ci.n == 5
    assert ci.half_width == pytest.approx(2.776445105 * math.sqrt(2.5) / math.sqrt(5), rel=1e-9)
    ninety = mean_ci([2.0, 4.0], level=0.90)  # t(0.95, 1) = 6.3138, se = 1
    assert ninety.half_width == pytest.approx(6.3138, abs=1e-4)
    assert mean_ci([7.0]).half_width is None and mean_ci([7.0]).mean == 7.0
    assert mean_ci([None, float("nan"), 1.0, 3.0]).n == 2
    assert mean_ci([]).mean is None


def test_grid_axes_points_and_run_ids() -> None:
    cycle = parse_grid_option("channel.tdma.cycle_s=1,2.5")
    kind = parse_grid_option("vehicles.role=follower.estimator.kind=paper,hold")
    assert [lv.overrides for lv in cycle.levels] == [("channel.tdma.cycle_s=1",),
                                                     ("channel.tdma.cycle_s=2.5",)]
    points = grid_points([cycle, kind])
    assert len(points) == 4
    assert points[1].coords == {"channel.tdma.cycle_s": 1, "vehicles.role=follower.estimator.kind": "hold"}
    ids = {run_id(p, [cycle, kind], 3) for p in points}
    assert "cycle_s=2.5,kind=paper,seed=3" in ids and len(ids) == 4
    # Distinct axes with the same last part keep enough of their path to stay apart.
    a, b = parse_grid_option("vehicles.f1.controller.kv=1"), parse_grid_option("vehicles.f2.controller.kv=2")
    assert run_id(grid_points([a, b])[0], [a, b], 0) == "f1.controller.kv=1,f2.controller.kv=2,seed=0"
    weird = parse_grid_option("name=a/b")
    rid = run_id(grid_points([weird])[0], [weird], 0)
    assert "/" not in rid and "~" in rid  # made file-safe, with a hash to keep it unique
    for bad in ("channel.tdma.cycle_s", "x=1,,2", "=1"):
        with pytest.raises(ConfigError):
            parse_grid_option(bad)


def test_labelled_axes_set_several_fields_and_carry_coordinates() -> None:
    axis = axis_from_data("loss", {"levels": [
        {"label": "ge-0.1", "coords": {"mean_loss": 0.1}, "set": {"channel.loss.model": "gilbert_elliott",
                                                                  "channel.loss.p_good_to_bad": 0.01}},
    ]}, "grid.loss")
    (level,) = axis.levels
    assert level.overrides == ("channel.loss.model=gilbert_elliott", "channel.loss.p_good_to_bad=0.01")
    assert dict(level.coords) == {"loss": "ge-0.1", "mean_loss": 0.1}
    desai = {"desai": {"vehicles.role=follower.controller.kind": "desai"}}
    method = axis_from_data("method", {"levels": desai}, "g")
    assert method.columns == ("method",)
    with pytest.raises(ConfigError):
        grid_points([axis, axis_from_data("mean_loss", [1, 2], "g")])  # the column would be ambiguous


def test_summarize_groups_by_point_and_skips_missing_values() -> None:
    rows = [{"p": 1, "seed": 0, "m": 1.0}, {"p": 1, "seed": 1, "m": 3.0}, {"p": 2, "seed": 0, "m": None},
            {"p": 2, "seed": 1, "m": 5.0}]
    s = summarize(rows, ["p"], ["m"])
    assert [e["p"] for e in s] == [1, 2]
    assert s[0]["m.mean"] == 2.0 and s[0]["m.ci95"] == pytest.approx(12.7062, abs=1e-3) and s[0]["runs"] == 2
    assert s[1]["m.mean"] == 5.0 and s[1]["m.ci95"] is None and s[1]["m.n"] == 1
