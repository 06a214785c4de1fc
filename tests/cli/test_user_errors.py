"""User errors of every verb's paths: one line naming the option or file, exit 2, nothing written."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
STRAIGHT = str(ROOT / "mission" / "paper" / "straight_1m.yaml")


def _auvsim(*args: str, cwd: Path) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "auvform.cli", *args], capture_output=True, text=True,
                          timeout=120, cwd=cwd)


@pytest.fixture(scope="module")
def run_log(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A real two-second run log."""
    out = tmp_path_factory.mktemp("log") / "run"
    res = _auvsim("run", STRAIGHT, "--out", str(out), "--transport", "inproc", "--quiet",
                  "--set", "timing.duration_s=2", cwd=ROOT)
    assert res.returncode == 0, res.stderr
    return out / "run.mcap"


def _one_line_exit_2(res: subprocess.CompletedProcess, verb: str, message: str) -> None:
    assert res.returncode == 2, res.stderr
    assert res.stderr.splitlines() == [f"auvsim {verb}: error: {message}"]


def test_analyze_into_a_file_is_exit_2_in_one_line(tmp_path: Path, run_log: Path) -> None:
    (tmp_path / "file").write_text("mine")
    for flag in ("--plots", "--csv"):
        res = _auvsim("analyze", str(run_log), flag, "file", cwd=tmp_path)
        _one_line_exit_2(res, "analyze", f"{flag}: file is a file, not a folder")
        assert res.stdout == ""  # no report before the error
        res = _auvsim("analyze", str(run_log), flag, "file/sub", cwd=tmp_path)
        _one_line_exit_2(res, "analyze", f"{flag}: cannot create file/sub: file is a file, not a folder")
    assert (tmp_path / "file").read_text() == "mine"


def test_run_out_under_a_file_is_exit_2_in_one_line(tmp_path: Path) -> None:
    (tmp_path / "file").write_text("mine")
    res = _auvsim("run", STRAIGHT, "--out", "file/x", cwd=tmp_path)
    _one_line_exit_2(res, "run", "--out: cannot create the run folder file/x: a part of the path is a file, "
                                 "not a folder")
    res = _auvsim("run", STRAIGHT, "--out", "file", cwd=tmp_path)
    _one_line_exit_2(res, "run", "--out: file is a file, not a folder")


def test_a_missing_or_broken_log_is_exit_2_like_a_missing_mission(tmp_path: Path) -> None:
    _one_line_exit_2(_auvsim("run", "nope.yaml", cwd=tmp_path), "run",
                     "nope.yaml: (file): cannot read mission file: No such file or directory")
    _one_line_exit_2(_auvsim("analyze", "nope.mcap", cwd=tmp_path), "analyze", "nope.mcap: no such file")
    (tmp_path / "junk.mcap").write_bytes(b"not a log")
    _one_line_exit_2(_auvsim("analyze", "junk.mcap", cwd=tmp_path), "analyze",
                     "junk.mcap: not an MCAP file (it does not start with the MCAP magic bytes)")
    _one_line_exit_2(_auvsim("run", "--from", "junk.mcap", cwd=tmp_path), "run",
                     "junk.mcap: not an MCAP file (it does not start with the MCAP magic bytes)")
    assert not (tmp_path / "runs").exists()


def test_output_paths_of_the_other_verbs_are_checked_first(tmp_path: Path) -> None:
    (tmp_path / "file").write_text("mine")
    cases = [
        ("sweep", [STRAIGHT, "--grid", "channel.tdma.cycle_s=1", "--out", "file"], "--out: file is a file, "
         "not a folder"),
        ("study", [str(ROOT / "mission" / "experiments" / "link_degradation.yaml"), "--out", "file/s"],
         "--out: cannot create file/s: file is a file, not a folder"),
        ("tune", [STRAIGHT, "--param", "vehicles.e0.controller.kv=0.5:2", "--out", "file"],
         "--out: file is a file, not a folder"),
        ("link-budget", ["--preset", "desert_bpsk", "--ranges", "100", "--plot", "file/x.png"],
         "--plot: cannot create file/x.png: file is a file, not a folder"),
        ("link-budget", ["--preset", "desert_bpsk", "--ranges", "100", "--plot", "plot"],
         "--plot: expected a .png file name (got plot)"),
        ("build-fmus", ["--out", "file"], "--out: file is a file, not a folder"),
    ]
    for verb, args, message in cases:
        _one_line_exit_2(_auvsim(verb, *args, cwd=tmp_path), verb, message)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["file"]


@pytest.mark.parametrize(("flags", "message"), [
    (["--realtime", "--rtf", "0"], "argument --rtf: must be a finite number > 0 (got '0')"),
    (["--realtime", "--rtf", "nan"], "argument --rtf: must be a finite number > 0 (got 'nan')"),
    (["--live", "70000"], "argument --live: must be a port number in 0..65535 (got '70000')"),
    (["--connect", "garbage"], "--connect: 'garbage' is not a Zenoh endpoint (PROTOCOL/ADDRESS, e.g. "
     "tcp/10.0.0.1:7447)"),
])
def test_run_flags_that_cannot_work_are_refused_before_anything_starts(tmp_path: Path, flags: list[str],
                                                                       message: str) -> None:
    res = _auvsim("run", STRAIGHT, "--out", "out", "--quiet", *flags, cwd=tmp_path)
    assert res.returncode == 2, res.stderr
    assert "Traceback" not in res.stderr
    assert res.stderr.splitlines()[-1] == f"auvsim run: error: {message}"
    assert not (tmp_path / "out").exists()


def test_ray_placement_without_ray_says_what_to_install(tmp_path: Path) -> None:
    # Ray made unimportable in the child (None in sys.modules), whether this machine has it or not.
    hide_ray = "import sys; sys.modules['ray'] = None; from auvform.cli import entry; entry()"
    res = subprocess.run([sys.executable, "-c", hide_ray, "run", STRAIGHT, "--out", "out",
                          "--ray-address", "auto"], capture_output=True, text=True, timeout=120, cwd=tmp_path)
    _one_line_exit_2(res, "run", "--ray-address: ray is not installed: pip install 'auvform[cluster]'")
    assert not (tmp_path / "out").exists()


def test_a_folder_given_for_a_log_is_named_as_such(tmp_path: Path, run_log: Path) -> None:
    folder = run_log.parent
    for verb, args in (("analyze", [str(folder)]), ("run", ["--from", str(folder)]),
                       ("export", [str(folder), "--ros2", "bag.mcap"])):
        _one_line_exit_2(_auvsim(verb, *args, cwd=tmp_path), verb,
                         f"{folder}: is a run folder, not its log: give {run_log}")
    (tmp_path / "empty").mkdir()
    _one_line_exit_2(_auvsim("analyze", "empty", cwd=tmp_path), "analyze",
                     "empty: is a directory, not an MCAP run log")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["empty"]


@pytest.mark.parametrize("duration", ["0", "-5", "nan", "inf"])
def test_demo_and_bench_durations_must_be_positive(tmp_path: Path, duration: str) -> None:
    for verb in ("demo", "bench"):
        res = _auvsim(verb, "--duration", duration, cwd=tmp_path)
        assert res.returncode == 2 and "Traceback" not in res.stderr, res.stderr
        assert res.stderr.splitlines()[-1] == (f"auvsim {verb}: error: argument --duration: must be a finite "
                                               f"number > 0 (got {duration!r})")


@pytest.mark.parametrize(("flag", "value", "message"), [
    ("--run-id", "a/b", "run id 'a/b' is not a valid key segment (letters, digits, '-', '_')"),
    ("--prefix", "a**b", "key prefix 'a**b' is not a valid key segment (letters, digits, '-', '_')"),
])
def test_a_service_s_run_id_or_prefix_that_is_no_key_segment_is_refused(tmp_path: Path, flag: str, value: str,
                                                                        message: str) -> None:
    args = {"--run-id": "x", "--prefix": "auvsim", flag: value}
    for verb in ("agent", "mission", "recorder"):
        extra = {"agent": ["--id", "e0"], "recorder": ["--out", "r.mcap"], "mission": []}[verb]
        res = _auvsim(verb, "--mission", STRAIGHT, *[a for kv in args.items() for a in kv], *extra,
                      "--connect", "tcp/127.0.0.1:1", cwd=tmp_path)
        assert res.returncode == 2 and "Traceback" not in res.stderr, res.stderr
        assert res.stderr.splitlines()[-1] == f"auvsim {verb}: error: argument {flag}: {message}"
    assert list(tmp_path.iterdir()) == []
