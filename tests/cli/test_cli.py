"""The `auvsim` command itself: help, validate, errors without tracebacks."""

from __future__ import annotations

import resource
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]


def _auvsim(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "auvform.cli", *args], capture_output=True, text=True,
                          timeout=120, cwd=ROOT)


def test_help_lists_the_verbs() -> None:
    res = _auvsim("--help")
    assert res.returncode == 0
    for verb in ("build-fmus", "run", "agent", "mission", "recorder", "router", "analyze", "sweep", "tune",
                 "bench", "paper", "validate"):
        assert verb in res.stdout


def test_validate_checks_every_file_and_names_the_field(tmp_path: Path) -> None:
    bad = tmp_path / "bad.yaml"
    bad.write_text((ROOT / "mission" / "formation_change.yaml").read_text().replace("l_d: 4,", "l_d: -4,", 1))
    res = _auvsim("validate", str(bad), "mission/formation_change.yaml")
    assert res.returncode == 2
    assert "vehicles[f1].formation.l_d: must be > 0" in res.stderr
    assert "Traceback" not in res.stderr
    assert "mission/formation_change.yaml: ok" in res.stdout


def test_validate_states_the_analytic_mean_loss_of_a_lossy_link() -> None:
    # The whole loss mapping is replaced: the file's Bernoulli p would have no effect under Gilbert-Elliott.
    res = _auvsim("validate", "mission/formation_change_acoustic.yaml",
                  "--set", "channel.loss={model: gilbert_elliott, p_good_to_bad: 0.1, p_bad_to_good: 0.3}")
    assert res.returncode == 0, res.stderr
    # A quarter of the frames are sent in the bad state, where every frame is lost.
    assert "mean frame loss 25.0% (gilbert_elliott)" in res.stdout
    plain = _auvsim("validate", "mission/formation_change.yaml")
    assert "mean frame loss" not in plain.stdout


def test_analyze_of_a_file_that_is_not_mcap_is_a_clear_error(tmp_path: Path) -> None:
    junk = tmp_path / "junk.mcap"
    junk.write_bytes(b"this is not an mcap file")
    res = _auvsim("analyze", str(junk))
    assert res.returncode != 0
    assert "junk.mcap" in res.stderr and "Traceback" not in res.stderr


def test_bench_refuses_a_repeat_count_below_one() -> None:
    res = _auvsim("bench", "--repeat", "0")
    assert res.returncode == 2
    assert "--repeat: must be a whole number >= 1 (got '0')" in res.stderr
    assert "Traceback" not in res.stderr


def test_validate_lists_every_problem_and_a_binary_file_is_one_line(tmp_path: Path) -> None:
    bad = tmp_path / "bad.yaml"
    text = (ROOT / "mission" / "formation_change.yaml").read_text()
    bad.write_text(text.replace("l_d: 4,", "l_d: -4,", 1) + "colour: red\n")
    binary = tmp_path / "binary.yaml"
    binary.write_bytes(b"\x00\xff\xfe\x89 not text")
    res = _auvsim("validate", str(bad), str(binary))
    assert res.returncode == 2
    lines = res.stderr.splitlines()
    assert f"auvsim validate: error: {bad}: vehicles[f1].formation.l_d: must be > 0 (got -4.0)" in lines
    assert any(line.startswith(f"auvsim validate: error: {bad}: colour: unknown field") for line in lines)
    assert [line for line in lines if str(binary) in line] == [
        f"auvsim validate: error: {binary}: (file): not UTF-8 text (byte 1 is 0xff): "
        "a mission file is YAML text"]
    assert "Traceback" not in res.stderr


def test_run_of_a_file_that_is_not_text_is_exit_2_in_one_line(tmp_path: Path) -> None:
    binary = tmp_path / "binary.yaml"
    binary.write_bytes(bytes(range(256)))
    out = tmp_path / "out"
    res = _auvsim("run", str(binary), "--out", str(out))
    assert res.returncode == 2
    assert res.stderr.splitlines() == [
        f"auvsim run: error: {binary}: (file): not UTF-8 text (byte 128 is 0x80): "
        "a mission file is YAML text"]
    assert not out.exists()


def _alias_bomb() -> str:
    """Nine nested anchors of nine items each: a few lines that expand to 9**9 values."""
    lines = ["a: &a [x, x, x, x, x, x, x, x, x]"]
    for prev, name in zip("abcdefgh", "bcdefghi", strict=True):
        lines.append(f"{name}: &{name} [{', '.join([f'*{prev}'] * 9)}]")
    return "\n".join([*lines, "name: *i", ""])


def test_an_alias_bomb_is_refused_at_once_by_validate_and_run(tmp_path: Path) -> None:
    bomb = tmp_path / "bomb.yaml"
    bomb.write_text(_alias_bomb())
    out = tmp_path / "out"
    for verb, *extra in (("validate",), ("run", "--out", str(out))):
        # Formatting or walking the expanded value spun a CPU for minutes. The bound is on the CPU time
        # the command takes (2 s, generous: it takes a few tenths), not on wall time, which a loaded
        # machine stretches many times over; the wall timeout only keeps a regression from hanging.
        before = resource.getrusage(resource.RUSAGE_CHILDREN)
        res = subprocess.run([sys.executable, "-m", "auvform.cli", verb, str(bomb), *extra],
                             capture_output=True, text=True, timeout=120, cwd=ROOT)
        after = resource.getrusage(resource.RUSAGE_CHILDREN)
        assert (after.ru_utime + after.ru_stime) - (before.ru_utime + before.ru_stime) < 2.0
        assert res.returncode == 2
        assert res.stderr.splitlines() == [
            f"auvsim {verb}: error: {bomb}: line 6: refused: its aliases expand to more than 100000 values"]
    assert not out.exists()


def test_an_override_that_changes_nothing_is_refused_naming_the_model() -> None:
    res = _auvsim("validate", "mission/paper/straight_1m.yaml", "--set", "channel.loss.p=0.3")
    assert res.returncode == 2
    assert res.stderr.splitlines() == [
        "auvsim validate: error: mission/paper/straight_1m.yaml: channel.loss.p: "
        "only used with model: bernoulli (model is none)"]


def test_a_study_file_given_to_run_or_validate_and_a_mission_given_to_study_say_which_verb(
        tmp_path: Path) -> None:
    study, mission = "mission/experiments/navigation.yaml", "mission/paper/straight_1m.yaml"
    out = tmp_path / "out"
    for verb, *extra in (("validate",), ("run", "--out", str(out))):
        res = _auvsim(verb, study, *extra)
        assert res.returncode == 2
        assert res.stderr.splitlines() == [
            f"auvsim {verb}: error: {study}: (file): this is a study file: use `auvsim study {study}`"]
    res = _auvsim("study", mission, "--out", str(out))
    assert res.returncode == 2
    assert res.stderr.splitlines() == [
        f"auvsim study: error: {mission}: (file): this is a mission file: use `auvsim run {mission}` or "
        f"`auvsim validate {mission}`"]
    assert not out.exists()


def test_a_bad_override_of_a_rerun_names_the_log_and_leaves_nothing_behind(tmp_path: Path) -> None:
    first = tmp_path / "first"
    mission = str(ROOT / "mission" / "formation_change.yaml")
    made = subprocess.run([sys.executable, "-m", "auvform.cli", "run", mission,
                           "--transport", "inproc", "--set", "timing.duration_s=2",
                           "--set", "inflection_points=[]", "--out", str(first)],
                          capture_output=True, text=True, timeout=300, cwd=tmp_path)
    assert made.returncode == 0, made.stderr
    log = first / "run.mcap"
    for out in (["--out", str(tmp_path / "again")], []):  # without --out: the default folder in the cwd
        res = subprocess.run([sys.executable, "-m", "auvform.cli", "run", "--from", str(log),
                              "--set", "vehicles.f1.formation.l_d=-1", *out],
                             capture_output=True, text=True, timeout=120, cwd=tmp_path)
        assert res.returncode == 2
        assert res.stderr.splitlines() == [
            f"auvsim run: error: {log} (the mission recorded in the log): vehicles[f1].formation.l_d: "
            "must be > 0 (got -1.0)"]
        assert sorted(p.name for p in tmp_path.iterdir()) == ["first"]


def test_star_on_a_follower_field_names_the_leader_and_the_role_selector() -> None:
    res = _auvsim("validate", "mission/paper/straight_1m.yaml", "--set", "vehicles.*.estimator.kind=hold")
    assert res.returncode == 2
    assert res.stderr.splitlines() == [
        "auvsim validate: error: mission/paper/straight_1m.yaml: --set vehicles.*.estimator.kind: "
        "vehicles[leader] is the leader, which has no estimator: select the followers with "
        "vehicles.role=follower.estimator.kind"]
    ok = _auvsim("validate", "mission/paper/straight_1m.yaml",
                 "--set", "vehicles.role=follower.estimator.kind=hold")
    assert ok.returncode == 0, ok.stderr


def test_only_the_processes_that_load_fmus_skip_the_interpreters_teardown() -> None:
    from auvform.cli import _loads_fmus

    assert _loads_fmus(["run", "m.yaml", "--transport", "inproc"])
    assert _loads_fmus(["run", "m.yaml", "--transport=inproc", "--quiet"])
    assert _loads_fmus(["agent", "m.yaml", "--vehicle", "f1"])
    assert _loads_fmus(["demo"])
    assert _loads_fmus(["check-fmu", "x.fmu"])
    assert not _loads_fmus(["run", "m.yaml"])  # zenoh, the default: the launcher loads none
    assert not _loads_fmus(["run", "inproc.yaml", "--out", "inproc"])
    assert not _loads_fmus(["validate", "m.yaml", "--transport", "inproc"])
    assert not _loads_fmus(["sweep", "m.yaml"])
    assert not _loads_fmus([])
