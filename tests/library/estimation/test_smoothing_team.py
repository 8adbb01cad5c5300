"""Several robots in one iSAM2 (pgr.library.estimation.smoothing.team_smoother_loop, runs.run_mrclam_team): a
second robot whose heading went wrong before its first reading is corrected by the landmarks the first
robot mapped; bad input is one clear error."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest

from pgr.library.datasets.loaders import DatasetError
from pgr.library.errors import ParameterError
from pgr.library.estimation.motion import unicycle_motion
from pgr.library.geometry.pose import wrap

gtsam = pytest.importorskip("gtsam")

from pgr.library.estimation.smoothing import (  # noqa: E402
    ISAM2Slam,
    RobotStream,
    SharedGraph,
    SmootherConfig,
    smoother_loop,
    team_smoother_loop,
)
from support import ROOT  # noqa: E402

M = np.diag([0.02**2, 0.1**2])  # per odometry step (speed, turn rate)
Q = np.diag([1e-4, 1e-4, 1e-3])
R = np.diag([0.05**2, 0.01**2])
P0 = np.diag([1e-6, 1e-6, 1e-6])
LMS = {10: (2.0, 3.0), 11: (4.0, -1.5), 12: (1.0, -2.0), 13: (3.5, 4.5), 14: (-1.5, 1.0)}


def _robot(seed: int, x0, v: float, w: float, t0: float, n: int = 61, bias_until: int = 0, bias: float = 0.0):
    """A unicycle under (v, w) for n records 0.1 s apart; its logged turn rate is ``bias`` off for the
    first ``bias_until`` records (the heading error is made before the first reading, at record 12);
    then a reading of every landmark each 4 records."""
    rng = np.random.default_rng(seed)
    dt = 0.1
    truth = [np.asarray(x0, dtype=float)]
    for _ in range(n - 1):
        truth.append(unicycle_motion(truth[-1], v, w, dt)[0])
    truth = np.array(truth)
    odo_t = t0 + np.arange(n) * dt
    controls = np.column_stack([np.full(n, v), np.full(n, w)])
    controls[:bias_until, 1] += bias
    scan_k = list(range(12, n - 1, 4))
    scans, labels = [], []
    for k in scan_k:
        z = []
        for m in LMS.values():
            d = np.asarray(m) - truth[k, :2]
            z.append(
                [
                    math.hypot(*d) + rng.normal(0, 0.02),
                    wrap(math.atan2(d[1], d[0]) - truth[k, 2]) + rng.normal(0, 0.005),
                ]
            )
        scans.append(np.array(z))
        labels.append(list(LMS))
    stream = RobotStream(
        x0=truth[0],
        P0=P0,
        odo_t=odo_t,
        controls=controls,
        motion=unicycle_motion,
        M=M,
        Q_rate=Q,
        scan_t=odo_t[scan_k],
        scans=scans,
        R_of=lambda z: R,
        labels=labels,
    )
    return stream, truth


def _rms(a, b) -> float:
    return float(np.sqrt(np.mean(np.sum((a[:, :2] - b[:, :2]) ** 2, axis=1))))


def test_a_second_robots_heading_error_is_corrected_by_the_first_robots_landmarks():
    a, truth_a = _robot(1, (0.0, 0.0, 0.1), 0.8, 0.3, t0=0.0)
    b, truth_b = _robot(2, (3.0, 0.5, 2.0), 0.8, -0.2, t0=0.45, bias_until=12, bias=0.15)  # 0.18 rad by record 12
    cfg = SmootherConfig()
    alone = smoother_loop(b, cfg)
    ra, rb = team_smoother_loop([a, b], cfg)
    e_alone, e_team = _rms(alone.poses, truth_b), _rms(rb.poses, truth_b)
    assert e_alone > 0.2  # alone, the map turns with the heading error: nothing observes it
    assert e_team < 0.3 * e_alone
    assert abs(wrap(rb.poses[-1, 2] - truth_b[-1, 2])) < 0.03
    assert _rms(ra.poses, truth_a) < 0.05  # the first robot is not pulled off by the second
    # one map: the same landmarks (all five, by label) in both results, near their true positions
    assert ra.labels == rb.labels and sorted(ra.labels) == sorted(LMS)
    np.testing.assert_array_equal(ra.landmarks, rb.landmarks)
    lm = np.array([LMS[k] for k in ra.labels])
    assert float(np.max(np.linalg.norm(ra.landmarks - lm, axis=1))) < 0.1
    # the online estimate exists for both and is finite
    assert np.all(np.isfinite(ra.online)) and np.all(np.isfinite(rb.online))
    # one robot through the team loop is the single-robot loop
    (solo,) = team_smoother_loop([b], cfg)
    np.testing.assert_allclose(solo.poses, alone.poses, atol=1e-9)


def test_bad_team_input_is_one_clear_error(tmp_path):
    a, _ = _robot(1, (0.0, 0.0, 0.1), 0.8, 0.3, t0=0.0, n=20)
    with pytest.raises(ParameterError, match="at least one robot"):
        team_smoother_loop([])
    from dataclasses import replace

    with pytest.raises(ParameterError, match="known association"):
        team_smoother_loop([a, replace(a, labels=None)])
    sh = SharedGraph()
    ISAM2Slam(a, shared=sh, robot=0)
    with pytest.raises(ParameterError, match="not yet in the team"):
        ISAM2Slam(a, shared=sh, robot=0)
    with pytest.raises(ParameterError, match="known map"):
        ISAM2Slam(a, known_map={1: (0.0, 0.0)}, shared=sh, robot=1)
    with pytest.raises(ParameterError, match="SlamInputs"):
        team_smoother_loop([a, (a.x0, a.P0)])

    from pgr.library.datasets.loaders import load_mrclam
    from pgr.studies.dataset_runs import run_mrclam_team

    with pytest.raises(ParameterError, match="at least one MRCLAM robot"):
        run_mrclam_team([])
    with pytest.raises(DatasetError, match="robot 7 does not exist"):
        load_mrclam(tmp_path, 7)
    with pytest.raises(DatasetError, match="robot 7 does not exist"):  # an unknown robot of a folder
        run_mrclam_team(tmp_path, [7])
    with pytest.raises(DatasetError, match="does not exist"):  # a folder without robots
        run_mrclam_team(tmp_path)


DATA = ROOT.parent / "shared" / "data" / "mrclam" / "MRCLAM_Dataset6"


def _slice(dst: Path, seconds: float) -> Path:
    """The first ``seconds`` of every robot of Dataset 6, as the dataset's own files."""
    dst.mkdir()
    t0 = None
    for f in sorted(DATA.iterdir()):
        lines = f.read_text().splitlines()
        if f.name.startswith("Robot"):
            rows = [ln for ln in lines if ln and not ln.startswith("#")]
            t0 = float(rows[0].split()[0]) if t0 is None else t0
            lines = [ln for ln in lines if ln.startswith("#") or (ln and float(ln.split()[0]) <= t0 + seconds)]
        (dst / f.name).write_text("\n".join(lines) + "\n")
    return dst


def test_cli_team_bad_input_is_one_line(tmp_path, capsys):
    from pgr.app.cli import main

    out = str(tmp_path / "o")
    with pytest.raises(SystemExit):  # neither a number nor 'all': argparse's one line
        main(["slam", "mrclam", str(tmp_path), "--robot", "some", "--out", out])
    assert "not a robot number or 'all'" in capsys.readouterr().err
    assert main(["slam", "mrclam", str(tmp_path), "--robot", "all", "--out", out])  # the EKF has no team
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "--backend isam2" in err[0]
    assert main(["slam", "mrclam", str(tmp_path), "--robot", "all", "--backend", "isam2", "--out", out])
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "robot" in err[0]  # no robots in that folder


@pytest.mark.slow
@pytest.mark.skipif(not (DATA / "Barcodes.dat").is_file(), reason="MRCLAM Dataset 6 not present")
def test_cli_team_writes_a_folder_per_robot_and_a_team_summary(tmp_path):
    from pgr.app.cli import main
    from pgr.library.datasets.loaders import load_mrclam
    from pgr.studies.dataset_runs import run_mrclam_team

    d = _slice(tmp_path / "d", 60.0)
    a = load_mrclam(d, 1)
    with pytest.raises(ParameterError, match="distinct"):
        run_mrclam_team([a, a])
    team = run_mrclam_team(d, [1, 2])  # a TeamRun of the result family, which draws itself
    assert team.success and team.robots == [1, 2] and team.message.startswith("a team of 2 in one smoother")
    assert [r.dataset for r in team.runs] == ["mrclam-team-robot1-known", "mrclam-team-robot2-known"]
    assert json.loads(json.dumps(team.to_dict()))["runs"][1]["backend"] == "isam2"
    fig = team.plot()
    assert fig.axes[0].get_title().startswith("2 robots in one smoother")
    import matplotlib.pyplot as plt

    plt.close(fig)
    out = tmp_path / "o"
    assert (
        main(["slam", "mrclam", str(d), "--robot", "all", "--backend", "isam2", "--out", str(out), "--no-figure"]) == 0
    )
    s = json.loads((out / "summary.json").read_text())
    assert s["robots"] == [1, 2, 3, 4, 5] and [p["robot"] for p in s["per_robot"]] == s["robots"]
    assert all(math.isfinite(v) and v < 1.0 for v in s["position_rmse_m"])
    for k in s["robots"]:
        assert (out / f"robot{k}" / "path.csv").is_file() and (out / f"robot{k}" / "summary.json").is_file()


def test_the_team_takes_the_final_batch_solution_for_every_robot():
    """With ``final_batch`` the team's graph is solved once more after every robot has finished: the two
    robots' results share that solution (one map, the same iteration count), not iSAM2's lazy estimate,
    both paths stay within 5 cm of the truth, and a robot alone through the team loop still equals the
    single-robot loop."""
    a, truth_a = _robot(1, (0.0, 0.0, 0.1), 0.8, 0.3, t0=0.0)
    b, truth_b = _robot(2, (3.0, 0.5, 2.0), 0.8, -0.2, t0=0.45, bias_until=12, bias=0.15)
    lazy = SmootherConfig(relinearize_threshold=10.0, final_iterations=0)
    batch = SmootherConfig(relinearize_threshold=10.0, final_iterations=0, final_batch=True)
    la, lb = team_smoother_loop([a, b], lazy)
    ba, bb = team_smoother_loop([a, b], batch)
    assert ba.counts["final_batch_iterations"] == bb.counts["final_batch_iterations"] >= 1
    np.testing.assert_array_equal(ba.landmarks, bb.landmarks)
    assert not np.allclose(ba.landmarks, la.landmarks, rtol=0.0, atol=1e-9)  # the solution, not iSAM2's
    for got, truth in ((ba, truth_a), (bb, truth_b)):
        assert _rms(got.poses, truth) < 0.05
    np.testing.assert_array_equal(bb.online, lb.online)  # the online estimate is iSAM2's, as it ran
    alone = smoother_loop(b, batch)
    (solo,) = team_smoother_loop([b], batch)
    np.testing.assert_allclose(solo.poses, alone.poses, atol=1e-9)
