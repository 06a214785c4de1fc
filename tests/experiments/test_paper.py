"""The paper's claims (section 5) with the real Unicycle FMU, the real controller and a perfect link."""

from __future__ import annotations

from pathlib import Path

import pytest

from auvform.experiments.paper import PAPER_DIR, error_peaks, run_scenario

BAND = 0.05


@pytest.fixture(scope="module")
def rows(tmp_path_factory: pytest.TempPathFactory) -> dict[str, dict[str, object]]:
    work = tmp_path_factory.mktemp("paper")
    out: dict[str, dict[str, object]] = {}
    for name in ("straight_1m", "straight_2m", "curve_yaw_error", "blended"):
        for r in run_scenario(PAPER_DIR / f"{name}.yaml", Path(work)):
            out.setdefault(name, {})[r.follower] = r
    return out


def test_every_follower_converges_into_the_band(rows) -> None:
    for scenario, followers in rows.items():
        for fid, r in followers.items():
            assert r.settling_time_s is not None, (scenario, fid)
            assert r.final_error_m < BAND, (scenario, fid, r.final_error_m)


def test_larger_initial_error_settles_later(rows) -> None:
    for angle in ("e0", "e90", "e180", "e270"):
        assert rows["straight_2m"][angle].settling_time_s > rows["straight_1m"][angle].settling_time_s, angle


def test_converges_from_all_three_yaw_errors_and_larger_errors_take_longer(rows) -> None:
    r = rows["curve_yaw_error"]
    assert r["yaw15"].settling_time_s < r["yaw45"].settling_time_s < r["yaw90"].settling_time_s
    assert all(x.final_error_m < BAND for x in r.values())


def test_blended_path_error_is_bounded_and_peaks_at_the_changeovers(rows) -> None:
    f1 = rows["blended"]["f1"]
    assert f1.peak_error_m < 0.2
    assert "peak" in f1.late_peak
    # Each reported peak follows a changeover within two seconds.
    for part in f1.late_peak.split("; "):
        t = float(part.split("at t = ")[1].split(" s")[0])
        changeover = float(part.split("(changeover ")[1].split(" s")[0])
        if float(part.split("peak ")[1].split(" m")[0]) > 0.03:
            assert 0.0 <= t - changeover <= 2.0, part


def test_error_peaks_finds_separated_maxima() -> None:
    import numpy as np

    t = np.arange(0, 30, 0.1)
    err = 0.1 * np.exp(-((t - 10) ** 2)) + 0.05 * np.exp(-((t - 20) ** 2))
    peaks = error_peaks(t, err, after_s=5.0)
    assert [round(p[0]) for p in peaks] == [10, 20]
    assert peaks[0][1] == pytest.approx(0.1, abs=1e-3)
