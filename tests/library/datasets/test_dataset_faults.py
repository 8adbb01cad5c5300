"""Faulty data files: time going backwards, repeated stamps, impossible speeds, truncated files and
malformed lines are skipped and counted (``skipped``, in summary.json) or refused naming the file and
the line; never a traceback or a silently wrong result."""

from __future__ import annotations

import json
import math
import os
import shutil
from pathlib import Path

import numpy as np
import pytest

from pgr.app.cli import main
from pgr.library.datasets.loaders import MAX_ODOMETRY_GAP, DatasetError, load_mrclam, load_victoria_park
from support import ROOT

DATA = Path(os.environ.get("PGR_DATA_DIR", ROOT.parent / "shared" / "data"))
VP = DATA / "victoria_park"
MR = DATA / "mrclam" / "MRCLAM_Dataset6"
need_vp = pytest.mark.skipif(not (VP / "aa3_dr.mat").is_file(), reason="Victoria Park data not present")
need_mr = pytest.mark.skipif(not (MR / "Barcodes.dat").is_file(), reason="MRCLAM Dataset 6 not present")

HEAD = 4  # comment lines at the top of every MRCLAM data file


# -- MRCLAM: a short copy of robot 1 (the first 120 s), edited line by line ----------------------------


@pytest.fixture
def mr(tmp_path) -> Path:
    dst = tmp_path / "mr"
    dst.mkdir()
    for f in ("Barcodes.dat", "Landmark_Groundtruth.dat"):
        shutil.copy(MR / f, dst / f)
    t_end = None
    for f in ("Odometry", "Measurement", "Groundtruth"):
        lines = (MR / f"Robot1_{f}.dat").read_text().splitlines(keepends=True)
        if t_end is None:
            t_end = float(lines[HEAD].split()[0]) + 120.0
        keep = lines[:HEAD] + [ln for ln in lines[HEAD:] if float(ln.split()[0]) <= t_end]
        (dst / f"Robot1_{f}.dat").write_text("".join(keep))
    return dst


def _edit(path: Path, index: int, fn) -> list[str]:
    """Change data line ``index`` (0 = the first after the comments) with ``fn(fields) -> fields``."""
    lines = path.read_text().splitlines(keepends=True)
    f = lines[HEAD + index].split()
    lines[HEAD + index] = " ".join(fn(f)) + "\n"
    path.write_text("".join(lines))
    return lines


@need_mr
def test_mrclam_clean_copy_has_no_skips(mr):
    d = load_mrclam(mr, 1)
    assert d.skipped["odometry_time_backwards"] == 0 and d.skipped["odometry_impossible_speed"] == 0


@need_mr
def test_an_odometry_row_in_the_past_is_skipped_and_counted(mr, tmp_path):
    _edit(mr / "Robot1_Odometry.dat", 500, lambda f: [str(float(f[0]) - 5e4), f[1], f[2]])
    d = load_mrclam(mr, 1)
    assert d.skipped["odometry_time_backwards"] == 1
    assert np.all(np.diff(d.odometry[:, 0]) > 0)
    out = tmp_path / "o"
    assert main(["slam", "mrclam", str(mr), "--robot", "1", "--out", str(out), "--no-figure"]) == 0
    s = json.loads((out / "summary.json").read_text())
    assert s["counts"]["odometry_time_backwards"] == 1 and math.isfinite(s["position_rmse_m"])


@need_mr
def test_a_first_row_from_another_time_is_refused_with_its_line(mr):
    _edit(mr / "Robot1_Odometry.dat", 0, lambda f: [str(float(f[0]) - 1e6), f[1], f[2]])
    with pytest.raises(DatasetError, match=rf"Robot1_Odometry.dat: line {HEAD + 2}: the odometry jumps .* more than"):
        load_mrclam(mr, 1)
    assert MAX_ODOMETRY_GAP < 1e6


@need_mr
def test_a_scrambled_file_is_refused_with_the_first_line_back(mr):
    p = mr / "Robot1_Odometry.dat"
    lines = p.read_text().splitlines(keepends=True)
    body = lines[HEAD:]
    p.write_text("".join(lines[:HEAD] + body[::-1]))  # every row goes back in time
    with pytest.raises(DatasetError, match=rf"line {HEAD + 2}: time goes back .* scrambled or mixed file"):
        load_mrclam(mr, 1)


@need_mr
def test_repeated_stamps_are_counted(mr):
    p = mr / "Robot1_Odometry.dat"
    lines = p.read_text().splitlines(keepends=True)
    lines.insert(HEAD + 10, lines[HEAD + 9])
    p.write_text("".join(lines))
    d = load_mrclam(mr, 1)
    assert d.skipped["odometry_duplicate_stamps"] == 1 and d.skipped["odometry_time_backwards"] == 0


@need_mr
def test_an_impossible_speed_is_skipped_and_does_not_ruin_the_run(mr):
    from pgr.studies.dataset_runs import run_mrclam

    clean = run_mrclam(load_mrclam(mr, 1), "known").metrics["position_rmse_m"]
    _edit(mr / "Robot1_Odometry.dat", 300, lambda f: [f[0], "1e6", f[2]])
    d = load_mrclam(mr, 1)
    assert d.skipped["odometry_impossible_speed"] == 1
    rmse = run_mrclam(d, "known").metrics["position_rmse_m"]
    assert abs(rmse - clean) < 0.05, (rmse, clean)  # not 6.5 km


@need_mr
def test_a_truncated_file_is_refused_with_its_last_line(mr):
    p = mr / "Robot1_Groundtruth.dat"
    text = p.read_text()
    n_lines = text[: len(text) // 2].count("\n")
    cut = text[: len(text) // 2]
    cut = cut[: cut.rindex("\n") + 1] + "1248444500.1 0.5"  # ends inside a line
    p.write_text(cut)
    with pytest.raises(DatasetError, match=rf"line {n_lines + 1}: the file ends inside a line: truncated"):
        load_mrclam(mr, 1)
    p.write_text(cut[: cut.rindex("\n") + 1] + "1248444500.1 0.5 0.2 0.1")  # complete, without a final newline
    assert load_mrclam(mr, 1).groundtruth.shape[1] == 4


@need_mr
def test_malformed_lines_are_counted_and_too_many_refused(mr):
    p = mr / "Robot1_Measurement.dat"
    lines = p.read_text().splitlines(keepends=True)
    lines.insert(HEAD + 3, "1248444190.0 oops 1.0 0.1\n")
    p.write_text("".join(lines))
    assert load_mrclam(mr, 1).skipped["measurements_malformed_lines"] == 1
    p.write_text("".join(lines[:HEAD] + ["x y z w\n"] * 50 + lines[HEAD:]))
    with pytest.raises(DatasetError, match="51 lines are not 4 numbers"):
        load_mrclam(mr, 1)


# -- Victoria Park: the shipped MAT files with single records changed ---------------------------------


@pytest.fixture
def vp(tmp_path) -> Path:
    dst = tmp_path / "vp"
    (dst / "detections").mkdir(parents=True)
    for name in ("aa3_dr.mat", "aa3_gpsx.mat"):
        shutil.copy(VP / name, dst / name)
    shutil.copy(VP / "detections" / "VictoriaParkSinSincronizar.mat", dst / "detections")
    return dst


def _edit_mat(path: Path, fn) -> None:
    from scipy.io import loadmat, savemat

    m = {k: v for k, v in loadmat(path).items() if not k.startswith("__")}
    fn(m)
    savemat(path, m)


@need_vp
def test_victoria_park_time_going_back_is_skipped_and_counted(vp):
    from pgr.studies.dataset_runs import run_victoria_park

    def back(m):
        m["time"] = m["time"].astype(float)
        m["time"].flat[200] = m["time"].flat[100]  # back in time
        m["time"].flat[300] = m["time"].flat[299]  # a repeated stamp

    _edit_mat(vp / "aa3_dr.mat", back)
    _edit_mat(vp / "aa3_gpsx.mat", lambda m: m["timeGps"].flat.__setitem__(50, 0.0))
    _edit_mat(vp / "detections" / "VictoriaParkSinSincronizar.mat", lambda m: m["TLsr"].flat.__setitem__(20, 0.0))
    d = load_victoria_park(vp)
    assert d.skipped["odometry_time_backwards"] == 1 and d.skipped["odometry_duplicate_stamps"] == 1
    assert d.skipped["gps_time_backwards"] == 1 and d.skipped["scans_time_backwards"] == 1
    assert np.all(np.diff(d.odometry_time) > 0) and np.all(np.diff(d.gps_time) > 0)
    r = run_victoria_park(d, until=30.0)
    assert math.isfinite(r.metrics["position_rmse_m"])


@need_vp
def test_victoria_park_impossible_speed_is_skipped(vp):
    _edit_mat(vp / "aa3_dr.mat", lambda m: m["speed"].flat.__setitem__(500, 1e6))
    d = load_victoria_park(vp)
    assert d.skipped["odometry_impossible_speed"] == 1 and np.abs(d.speed).max() < 10


@need_vp
def test_victoria_park_reversed_time_is_refused(vp):
    _edit_mat(vp / "aa3_dr.mat", lambda m: m.__setitem__("time", m["time"][::-1].copy()))
    with pytest.raises(DatasetError, match=r"aa3_dr.mat: record 2: time goes back"):
        load_victoria_park(vp)
