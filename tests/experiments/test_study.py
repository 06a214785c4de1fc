"""`auvsim study`: study files, the shipped link-degradation study, and a small study end to end."""

from __future__ import annotations

import csv
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from auvform.config.loader import load_mission
from auvform.errors import ConfigError
from auvform.experiments.grid import grid_points
from auvform.experiments.study import load_study, markdown_table, run_study
from auvform.experiments.sweep import validate

STUDY = """
name: small
description: Two tiny sweeps.
mission: mission.yaml
seeds: 2
labels: {channel.tdma.cycle_s: TDMA cycle (s), method: estimator}
sweeps:
  - name: cycle
    title: Error against the cycle
    set: {timing.duration_s: 20, inflection_points.0.at.t: 8, inflection_points.1.at.t: 14,
          channel: micromodem_psk, channel.jitter_s: 0.1}
    grid:
      channel.tdma.cycle_s: [1, 2]
      method: {levels: {paper: {vehicles.role=follower.estimator.kind: paper},
                        hold: {vehicles.role=follower.estimator.kind: hold}}}
    figures:
      - {name: error_vs_cycle, x: channel.tdma.cycle_s, hue: method}
    table: {rows: [channel.tdma.cycle_s], columns: method, also: [mean.mean_age_of_information_s]}
  - name: loss
    title: Error against loss
    set: {timing.duration_s: 20, inflection_points.0.at.t: 8, inflection_points.1.at.t: 14,
          channel: micromodem_psk, channel.loss.model: bernoulli}
    grid:
      channel.loss.p: [0.0, 0.3]
    table: {rows: channel.loss.p}
"""


def _write_study(tmp_path: Path, missions_dir: Path, text: str = STUDY) -> Path:
    shutil.copy(missions_dir / "formation_change.yaml", tmp_path / "mission.yaml")
    path = tmp_path / "study.yaml"
    path.write_text(text)
    return path


def test_a_small_study_runs_its_sweeps_and_writes_tables_and_figures(missions_dir: Path,
                                                                     tmp_path: Path) -> None:
    study = _write_study(tmp_path, missions_dir)
    out = tmp_path / "out"
    argv = [sys.executable, "-m", "auvform.cli", "study", str(study), "--out", str(out), "--jobs", "2"]
    res = subprocess.run(argv, capture_output=True, text=True, timeout=180)
    assert res.returncode == 0, res.stderr
    assert "12/12 runs finished (12 started" in res.stderr
    report = (out / "study.md").read_text()
    assert res.stdout.strip() == report.strip()
    assert "## Error against the cycle" in report and "## Error against loss" in report
    assert "| TDMA cycle (s) | mean age of information (s), mean of followers | paper | hold |" in report
    assert "![" in report and "figures/error_vs_cycle.png" in report
    assert (out / "figures" / "error_vs_cycle.png").read_bytes()[:4] == b"\x89PNG"
    for sweep, rows in (("cycle", 8), ("loss", 4)):
        assert (out / sweep / "results.csv").read_text().count("\n") == rows + 1
    # The loss sweep's override reaches the runs: 30 % loss delivers far fewer frames than none.
    with open(out / "loss" / "results.csv", newline="") as f:
        pdr = {r["channel.loss.p"]: float(r["run.packet_delivery_ratio"]) for r in csv.DictReader(f)}
    assert pdr["0.3"] < pdr["0.0"] - 0.05
    again = subprocess.run([*argv, "--seeds", "2"], capture_output=True, text=True, timeout=180)
    assert again.returncode == 0, again.stderr
    assert "(0 started, 12 already done)" in again.stderr
    only = subprocess.run([*argv, "--only", "loss", "--seeds", "3"], capture_output=True, text=True,
                          timeout=180)
    assert only.returncode == 0, only.stderr
    assert "6/6 runs finished (2 started, 4 already done)" in only.stderr


def test_study_file_errors_name_the_key(missions_dir: Path, tmp_path: Path) -> None:
    cases = {
        "nonsense: 1\n" + STUDY: "nonsense",
        STUDY.replace("hue: method", "hue: methd"): "methd",
        STUDY.replace("seeds: 2", "seeds: 0"): "seeds",
        STUDY.replace("grid:\n      channel.loss.p: [0.0, 0.3]", "grid: {}"): "sweeps[1].grid",
        STUDY.replace("name: loss", "name: cycle"): "unique",
        STUDY.replace("table: {rows: channel.loss.p}",
                      "table: {rows: channel.loss.p, each: [run.duration_s]}"): "table.each: needs `columns`",
    }
    for text, needle in cases.items():
        path = _write_study(tmp_path, missions_dir, text)
        with pytest.raises(ConfigError) as exc:
            load_study(path)
        assert needle in str(exc.value), (needle, str(exc.value))
        assert str(path) in str(exc.value)


@pytest.mark.parametrize(("old", "new", "field", "bad"), [
    ("seeds: 2", "seeds: 2\nmetric: mean.rms_positon_error_m", "metric", "mean.rms_positon_error_m"),
    ("hue: method}", "hue: method, metric: run.wal_s}", "sweeps[0].figures[0].metric", "run.wal_s"),
    ("also: [mean.mean_age_of_information_s]", "also: [mean.mean_age_of_information]",
     "sweeps[0].table.also[0]", "mean.mean_age_of_information"),
    ("table: {rows: channel.loss.p}", "table: {rows: channel.loss.p, metric: mean.nothing}",
     "sweeps[1].table.metric", "mean.nothing"),
])
def test_a_misspelt_metric_in_a_study_file_is_refused_naming_its_field(
        missions_dir: Path, tmp_path: Path, old: str, new: str, field: str, bad: str) -> None:
    path = _write_study(tmp_path, missions_dir, STUDY.replace(old, new))
    with pytest.raises(ConfigError) as exc:
        load_study(path)
    assert str(exc.value).startswith(f"{path}: {field}: not a results column (got {bad!r}); ")


def test_a_metric_of_a_follower_the_mission_lacks_is_refused_before_anything_runs(missions_dir: Path,
                                                                                   tmp_path: Path) -> None:
    text = STUDY.replace("hue: method}", "hue: method, metric: f9.overshoot_m}")
    study = load_study(_write_study(tmp_path, missions_dir, text))  # the followers are the mission's
    out = tmp_path / "out"
    with pytest.raises(ConfigError) as exc:
        run_study(study, out, jobs=1)
    assert str(exc.value).startswith(f"{study.path}: sweeps[0].figures[0].metric: not a results column "
                                     "(got 'f9.overshoot_m'); ")
    assert not out.exists()


def test_a_study_file_that_is_not_a_yaml_mapping_is_one_line_naming_the_file(tmp_path: Path) -> None:
    cases = {
        b"\xff\xfe": "(file): not UTF-8 text (byte 0 is 0xff): a study file is YAML text",
        b"a: [1\n": "line 2: not valid YAML: expected ',' or ']', but got '<stream end>'",
        b"": "(top level): a study file must be a mapping",
        b"- 1\n": "(top level): a study file must be a mapping",
    }
    for data, message in cases.items():
        path = tmp_path / "study.yaml"
        path.write_bytes(data)
        with pytest.raises(ConfigError) as exc:
            load_study(path)
        assert str(exc.value) == f"{path}: {message}"


def test_the_shipped_study_is_valid_and_its_loss_levels_have_the_mean_loss_they_claim(
        missions_dir: Path) -> None:
    study = load_study(missions_dir / "experiments" / "link_degradation.yaml")
    assert [s.name for s in study.sweeps] == ["cycle", "loss"]
    total = 0
    for s in study.sweeps:
        followers, seed = validate(s.sweep)
        assert followers == ["f1", "f2"] and seed == 100
        total += len(grid_points(s.sweep.axes)) * study.seeds
    assert total <= 300  # keeps the study to minutes on two cores
    loss = study.sweeps[1].sweep
    for point in grid_points(loss.axes):
        mission = load_mission(loss.mission, [*loss.base_overrides, *point.overrides])
        coords = point.coords
        assert mission.channel.loss.model == coords["loss_model"]
        assert mission.channel.loss.mean_loss == pytest.approx(coords["mean_loss"], abs=2e-4)
        assert mission.channel.tdma is not None and mission.channel.tdma.slot_s == pytest.approx(2.0 / 3)
    cycle = study.sweeps[0].sweep
    first = grid_points(cycle.axes)[0]  # the 1 s cycle must fit 3 slots of guard + airtime
    assert load_mission(cycle.mission, [*cycle.base_overrides, *first.overrides]).channel.tdma.slot_s == \
        pytest.approx(1.0 / 3)


def test_markdown_table_cells_are_mean_and_interval() -> None:
    from auvform.experiments.results import Metric
    from auvform.experiments.study import TableSpec

    x, y = "mean.overshoot_m", "run.packet_delivery_ratio"
    summary = [{"c": 1, "m": "a", f"{x}.mean": 1.234, f"{x}.ci95": 0.1, f"{y}.mean": 0.5},
               {"c": 3, "m": "a", f"{x}.mean": 8.4123, f"{x}.ci95": 0.004737, f"{y}.mean": 0.5},
               {"c": 1, "m": "b", f"{x}.mean": 2.0, f"{x}.ci95": None, f"{y}.mean": 0.7},
               {"c": 2, "m": "a", f"{x}.mean": None, f"{x}.ci95": None, f"{y}.mean": None}]
    table = markdown_table(summary, TableSpec(("c",), "m", (Metric.parse(y),)), Metric.parse(x),
                           {"c": "C (s)"})
    lines = table.splitlines()
    assert lines[0] == "| C (s) | packet delivery ratio (whole run) | a | b |"
    assert lines[2] == "| 1 | 0.60 | 1.23 ± 0.1 | 2.00 |"
    assert lines[3] == "| 3 | 0.50 | 8.41 ± 0.0047 | - |"
    assert lines[4] == "| 2 | - | - | - |"


def test_each_gives_a_metric_per_column_where_also_gives_the_row_mean() -> None:
    # The leader's cross-track error depends on its guidance (the columns): its row mean belongs
    # to neither guidance, so `each` shows it per column.
    from auvform.experiments.results import Metric
    from auvform.experiments.study import TableSpec

    x, y = "mean.rms_position_error_m", "run.leader_rms_cross_track_error_m"
    summary = [{"v": 0.1, "g": "los", f"{x}.mean": 0.02, f"{y}.mean": 0.66, f"{y}.ci95": 0.01},
               {"v": 0.1, "g": "ilos", f"{x}.mean": 0.03, f"{y}.mean": 0.16}]
    table = markdown_table(summary, TableSpec(("v",), "g", each=(Metric.parse(y),)), Metric.parse(x), {})
    lines = table.splitlines()
    assert lines[0] == ("| v | los | ilos | leader RMS cross-track error (m): los "
                        "| leader RMS cross-track error (m): ilos |")
    assert lines[2] == "| 0.1 | 0.02 | 0.03 | 0.66 ± 0.01 | 0.16 |"
    also = markdown_table(summary, TableSpec(("v",), "g", (Metric.parse(y),)), Metric.parse(x), {})
    assert also.splitlines()[2] == "| 0.1 | 0.41 | 0.02 | 0.03 |"


@pytest.mark.parametrize("name", ["link_degradation", "navigation", "spacing_physical"])
def test_the_shipped_studies_set_what_they_set_when_star_meant_every_follower(missions_dir: Path,
                                                                              name: str) -> None:
    # `vehicles.role=follower.X` in the studies must give exactly the missions that `vehicles.*.X` gave
    # when `*` reached every follower and not the leader: each follower's `vehicles.ID.X` spelled out.
    study = load_study(missions_dir / "experiments" / f"{name}.yaml")
    selected = 0
    for s in study.sweeps:
        followers, _ = validate(s.sweep)
        for point in grid_points(s.sweep.axes):
            overrides = [*s.sweep.base_overrides, *point.overrides]
            by_id = [o.replace("vehicles.role=follower.", f"vehicles.{fid}.") for o in overrides
                     for fid in (followers if o.startswith("vehicles.role=follower.") else [""])]
            assert load_mission(s.sweep.mission, overrides) == load_mission(s.sweep.mission, by_id)
            selected += len(by_id) > len(overrides)
    assert selected or name == "spacing_physical"
