"""Dataset loaders and the dataset runs: bad input gives clear errors; the real runs beat dead reckoning.

The real datasets are not part of the repository; tests that need them look in ``$PGR_DATA_DIR``
(default: ``../shared/data`` next to the repository) and are skipped when they are absent.
"""

from __future__ import annotations

import os
import shutil
from pathlib import Path

import numpy as np
import pytest

from pgr.app.cli import main
from pgr.library.datasets.loaders import DatasetError, load_mrclam, load_victoria_park
from pgr.library.errors import ParameterError
from support import ROOT

DATA = Path(os.environ.get("PGR_DATA_DIR", ROOT.parent / "shared" / "data"))
VP = DATA / "victoria_park"
MR = DATA / "mrclam" / "MRCLAM_Dataset6"
need_vp = pytest.mark.skipif(not (VP / "aa3_dr.mat").is_file(), reason="Victoria Park data not present")
need_mr = pytest.mark.skipif(not (MR / "Barcodes.dat").is_file(), reason="MRCLAM Dataset 6 not present")


def _copy_vp(tmp_path: Path) -> Path:
    dst = tmp_path / "vp"
    (dst / "detections").mkdir(parents=True)
    for name in ("aa3_dr.mat", "aa3_gpsx.mat"):
        shutil.copy(VP / name, dst / name)
    shutil.copy(
        VP / "detections" / "VictoriaParkSinSincronizar.mat", dst / "detections" / "VictoriaParkSinSincronizar.mat"
    )
    return dst


@need_vp
def test_victoria_park_loads_as_shipped():
    d = load_victoria_park(VP)
    assert d.odometry_time.size == 61945 and len(d.scans) == 7249
    assert sum(len(z) for z in d.scans) == 52974
    b = np.concatenate([z[:, 1] for z in d.scans if len(z)])
    assert -np.pi / 2 - 1e-9 <= b.min() and b.max() <= np.pi / 2 + 1e-9  # 0..pi shifted to the heading
    assert d.gps.shape == (4466, 2)


@need_vp
def test_victoria_park_bad_files(tmp_path):
    with pytest.raises(DatasetError, match="not a directory"):
        load_victoria_park(tmp_path / "nope")
    dst = _copy_vp(tmp_path)
    (dst / "aa3_gpsx.mat").unlink()
    with pytest.raises(DatasetError, match="aa3_gpsx.mat: file not found"):
        load_victoria_park(dst)
    # truncated
    data = (VP / "aa3_gpsx.mat").read_bytes()
    (dst / "aa3_gpsx.mat").write_bytes(data[: len(data) // 3])
    with pytest.raises(DatasetError, match="aa3_gpsx.mat: not a readable MAT file"):
        load_victoria_park(dst)
    # wrong format: a text file, and a MAT file of other variables
    (dst / "aa3_gpsx.mat").write_text("time lon lat\n1 2 3\n")
    with pytest.raises(DatasetError, match="not a readable MAT file"):
        load_victoria_park(dst)
    shutil.copy(VP / "aa3_dr.mat", dst / "aa3_gpsx.mat")
    with pytest.raises(DatasetError, match="missing variable"):
        load_victoria_park(dst)


@need_vp
def test_victoria_park_single_bad_readings_are_skipped_and_counted(tmp_path):
    from scipy.io import loadmat, savemat

    dst = _copy_vp(tmp_path)
    p = dst / "detections" / "VictoriaParkSinSincronizar.mat"
    m = loadmat(p)
    zt = m["zt"]
    cell = np.array(zt[0, 5], dtype=float)
    cell[0, 0] = np.nan
    zt[0, 5] = cell
    zt[0, 6] = np.zeros((3, 0))  # an empty scan
    savemat(p, {"TLsr": m["TLsr"], "zt": zt, "time": m["time"], "u": m["u"]})
    d = load_victoria_park(dst)
    assert d.skipped["detections_bad"] == 1
    assert len(d.scans[5]) == zt[0, 5].shape[1] - 1 and len(d.scans[6]) == 0


@need_mr
def test_mrclam_loads_and_maps_barcodes():
    d = load_mrclam(MR, 1)
    assert d.odometry.shape == (61785, 3) and d.odometry[0, 0] == 0.0
    assert set(np.unique(d.measurements[:, 1]).astype(int)) <= set(range(6, 21))
    assert len(d.landmarks) == 15
    assert d.skipped["measurements_of_robots"] > 0


@need_mr
def test_mrclam_bad_input(tmp_path):
    with pytest.raises(DatasetError, match=r"robot 9 does not exist \(robots: 1, 2, 3, 4, 5\)"):
        load_mrclam(MR, 9)
    dst = tmp_path / "mr"
    dst.mkdir()
    for f in ("Barcodes.dat", "Landmark_Groundtruth.dat", "Robot1_Odometry.dat", "Robot1_Measurement.dat"):
        shutil.copy(MR / f, dst / f)
    with pytest.raises(DatasetError, match="Robot1_Groundtruth.dat: file not found"):
        load_mrclam(dst, 1)
    (dst / "Robot1_Groundtruth.dat").write_bytes(b"\x00\xff\x13binary")
    with pytest.raises(DatasetError, match="not a text file|no rows"):
        load_mrclam(dst, 1)
    (dst / "Robot1_Groundtruth.dat").write_text("a b c\n" * 100)
    with pytest.raises(DatasetError, match="no rows of 4 numbers"):
        load_mrclam(dst, 1)
    # truncated mid-line: refused, naming the line (tests/test_dataset_faults.py has the details)
    text = (MR / "Robot1_Groundtruth.dat").read_text()
    (dst / "Robot1_Groundtruth.dat").write_text(text[: len(text) // 2] + "1248444500.1 0.5")
    with pytest.raises(DatasetError, match="the file ends inside a line: truncated"):
        load_mrclam(dst, 1)


@need_mr
def test_mrclam_known_association_beats_dead_reckoning():
    from pgr.studies.dataset_runs import run_mrclam

    r = run_mrclam(load_mrclam(MR, 1), "known")
    m = r.metrics
    assert m["position_rmse_m"] < 0.7 < m["dead_reckoning_rmse_m"]
    assert m["landmark_rmse_m"] < 0.6 and r.landmarks.shape[0] == 15


@pytest.mark.slow
@need_mr
def test_mrclam_unknown_association_keeps_robot_3_on_its_map():
    """Robot 3 of Dataset 6 with unknown association: after a 24 s turn without readings a reading fits its
    own cluster and one 2.1 m away; without the ambiguity rule the filter takes the wrong one and ends above
    0.8 m path RMS, with it below 0.5 m."""
    from dataclasses import replace

    from pgr.studies.dataset_runs import MRCLAM_UNKNOWN, run_mrclam

    data = load_mrclam(MR, 3)
    assert run_mrclam(data, "unknown").metrics["position_rmse_m"] < 0.5
    off = replace(MRCLAM_UNKNOWN, association=replace(MRCLAM_UNKNOWN.association, ambiguity_separation=0.0))
    assert run_mrclam(data, "unknown", cfg=off).metrics["position_rmse_m"] > 0.8


@need_mr
def test_cli_slam_mrclam(tmp_path, capsys):
    import json

    assert main(["slam", "mrclam", str(MR), "--robot", "1", "--out", str(tmp_path), "--no-figure"]) == 0
    s = json.loads((tmp_path / "summary.json").read_text())
    for key in ("position_rmse_m", "dead_reckoning_rmse_m", "landmarks", "steps", "seconds", "landmark_rmse_m"):
        assert key in s
    from pgr.library.estimation import kernel

    ok, why = kernel.available()
    assert s["filter_kernel"]["scans"] == ("C" if ok else f"NumPy: {why}")
    # MRCLAM's control noise is a StepNoise (a floor and densities), which the kernel computes too
    assert s["filter_kernel"]["odometry"] == s["filter_kernel"]["scans"]
    assert (tmp_path / "map.csv").read_text().startswith("label,x,y")
    # the dataset's own time survives (pgr export stamps path.csv's t + time_origin_s): the Unix time
    # of the first odometry record, which the filter applies odometry_lag later
    from pgr.studies.dataset_runs import MRCLAMConfig

    first = next(ln for ln in (MR / "Robot1_Odometry.dat").read_text().splitlines() if ln.strip()[:1].isdigit())
    t_path = np.loadtxt(tmp_path / "path.csv", delimiter=",", skiprows=1, max_rows=1)[0]
    assert s["time_origin_s"] == pytest.approx(float(first.split()[0]), abs=1e-6) and s["time_origin_s"] > 1e9
    assert t_path == pytest.approx(MRCLAMConfig().odometry_lag, abs=1e-6)
    cov = np.loadtxt(tmp_path / "pose_cov.csv", delimiter=",", skiprows=1, ndmin=2)
    assert cov.shape[1] == 7 and np.all(cov[:, [1, 4, 6]] >= 0)


def test_cli_slam_errors_are_one_line(tmp_path, capsys):
    assert main(["slam", "victoria-park", str(tmp_path / "missing"), "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "not a directory" in err[0]
    assert main(["slam", "mrclam", str(tmp_path), "--robot", "3", "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "robot 3 does not exist" in err[0]


@need_vp
def test_victoria_park_first_300_s_beats_dead_reckoning(tmp_path):
    from pgr.app.plotting.slam import slam_figure
    from pgr.app.writers.slam_outputs import write_slam_outputs
    from pgr.studies.dataset_runs import run_victoria_park

    r = run_victoria_park(load_victoria_park(VP), until=300.0)
    m = r.metrics
    assert m["position_rmse_m"] < 3.0 and m["dead_reckoning_rmse_m"] > 3 * m["position_rmse_m"]
    assert r.landmarks.shape[0] > 30
    s = write_slam_outputs(r, tmp_path)
    slam_figure(r, tmp_path / "slam.png", reference_label="GPS")
    assert s["steps"] > 10_000 and (tmp_path / "slam.png").stat().st_size > 20_000


def _gps_jumps_one_by_one(gps, window=5, threshold=10.0):
    n = gps.shape[0]
    out = np.zeros(n, dtype=bool)
    for i in range(n):
        nb = np.concatenate([gps[max(0, i - window) : i], gps[i + 1 : min(n, i + window + 1)]])
        if len(nb):
            out[i] = float(np.hypot(*(gps[i] - np.median(nb, axis=0)))) > threshold
    return out


def test_gps_jumps_flags_isolated_fixes_as_the_definition_does():
    from pgr.studies.dataset_runs import gps_jumps

    rng = np.random.default_rng(5)
    path = np.cumsum(rng.normal(0.0, 1.0, (400, 2)), axis=0)
    path[[17, 18, 200, 399]] += (40.0, -25.0)  # a pair, a single fix and the last fix jump
    flags = gps_jumps(path)
    assert set(np.flatnonzero(flags)) >= {17, 18, 200, 399}
    for g in (path, path[:1], path[:7], path[:11], path[:12], rng.normal(0.0, 20.0, (300, 2))):
        assert np.array_equal(gps_jumps(g), _gps_jumps_one_by_one(g))
    assert np.array_equal(gps_jumps(path, window=2, threshold=3.0), _gps_jumps_one_by_one(path, 2, 3.0))
    for bad in (0, -1, 2.5, True):
        with pytest.raises(ParameterError, match="window"):
            gps_jumps(path, window=bad)


def test_the_cli_offers_the_back_ends_and_modes_the_runs_take():
    """``pgr slam``'s choices are written beside the parser (its start-up imports no estimator): held equal to
    the library's and the studies' here."""
    from pgr.app.cli import build_parser
    from pgr.studies.dataset_runs import BACKENDS, MODES

    sub = next(a for a in build_parser()._actions if a.dest == "command" or getattr(a, "choices", None))
    slam = sub.choices["slam"]
    datasets = next(a for a in slam._actions if a.dest == "dataset").choices
    for name in ("victoria-park", "mrclam", "rosbag"):
        backend = next(a for a in datasets[name]._actions if a.dest == "backend")
        assert tuple(backend.choices) == BACKENDS and backend.default == BACKENDS[0]
    mode = next(a for a in datasets["mrclam"]._actions if a.dest == "mode")
    assert tuple(mode.choices) == MODES and mode.default == MODES[0]
