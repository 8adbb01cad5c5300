import csv
import json
import os
import subprocess
import sys

import pytest

from pgr.app.cli import main
from pgr.app.config.scenario import builtin_scenario_path


def run_cli(*args):
    return subprocess.run([sys.executable, "-m", "pgr.app.cli", *args], capture_output=True, text=True, timeout=120)


def test_run_writes_summary_csv_and_figure(tmp_path):
    out = tmp_path / "o"
    assert main(["run", str(builtin_scenario_path("fig5-5")), "--out", str(out)]) == 0
    s = json.loads((out / "summary.json").read_text())
    assert s["outcome"] == "stopped"
    assert len(s["final_pose"]) == 3 and isinstance(s["time"], float)
    ev = s["events"][-1]
    assert ev["type"] == "singular_stop" and set(ev) >= {"t", "type", "pose"}
    with open(out / "trajectory.csv") as fh:
        rows = list(csv.reader(fh))
    assert rows[0][:6] == ["t", "x", "y", "theta", "u1", "u2"]
    assert len(rows) == s["steps"] + 2
    assert float(rows[-1][1]) == pytest.approx(s["final_pose"][0])
    png = (out / "trajectory.png").read_bytes()
    assert png[:8] == b"\x89PNG\r\n\x1a\n" and len(png) > 20000


@pytest.mark.parametrize("name", ["fig5-5", "fig6-11-closed-loop"])
def test_run_draws_the_figures_result_plot_draws(tmp_path, name):
    """``pgr run``'s figures are ``result.plot()`` of the same run (the plotters of ``pgr.plotters``), byte for
    byte: trajectory.png that of a run of one robot, closed_loop.png that of a closed-loop run."""
    from pgr.app.config.scenario import load_scenario, run_scenario
    from pgr.app.plotting import save
    from pgr.app.plotting.results import plot_simulation

    out = tmp_path / "o"
    assert main(["run", name, "--out", str(out)]) == 0
    sc = load_scenario(builtin_scenario_path(name))
    r = run_scenario(sc)
    save(plot_simulation(r, sc.name), tmp_path / "trajectory.png")
    assert (out / "trajectory.png").read_bytes() == (tmp_path / "trajectory.png").read_bytes()
    if name == "fig6-11-closed-loop":
        save(r.plot(title=f"{sc.name}: {r.outcome} with EKF-SLAM in the loop"), tmp_path / "closed_loop.png")
        assert (out / "closed_loop.png").read_bytes() == (tmp_path / "closed_loop.png").read_bytes()
    else:
        save(r.plot(title=sc.name), tmp_path / "plot.png")
        assert (tmp_path / "plot.png").read_bytes() == (tmp_path / "trajectory.png").read_bytes()
        assert not (out / "closed_loop.png").exists()


def test_the_plotting_modules_choose_no_backend():
    """Importing the plotting layer leaves the backend the user chose (Jupyter's, say); the CLI chooses Agg
    where it draws."""
    env = {k: v for k, v in os.environ.items() if k != "MPLBACKEND"}
    mods = "pgr.app.plotting, pgr.app.plotting.registry, pgr.app.plotting.results"
    code = f"import matplotlib; matplotlib.use('svg'); import {mods}; print(matplotlib.get_backend())"
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env)
    assert r.returncode == 0 and r.stdout.strip() == "svg", r.stderr
    code = f"import {mods}, matplotlib; print(matplotlib.get_backend())"
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env={**env, "MPLBACKEND": "pdf"})
    assert r.returncode == 0 and r.stdout.strip() == "pdf", r.stderr


def test_bad_scenario_exits_2_with_one_line(tmp_path):
    p = tmp_path / "bad.toml"
    p.write_text(builtin_scenario_path("fig2-4").read_text().replace("lambda1 = 0.1", "lambda1 = -3"))
    r = run_cli("run", str(p), "--out", str(tmp_path / "o"))
    assert r.returncode == 2
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1, r.stderr
    assert "bad.toml" in lines[0] and "lambda1 = -3" in lines[0] and "allowed" in lines[0]
    assert "Traceback" not in r.stderr


@pytest.mark.parametrize(
    "args",
    [("run", "/nonexistent.toml", "--out", "/tmp/x"), ("run",), ("frobnicate",), ("run", "x.toml")],
)
def test_usage_errors_are_one_line(args):
    r = run_cli(*args)
    assert r.returncode == 2
    assert len(r.stderr.strip().splitlines()) == 1, r.stderr
    assert "Traceback" not in r.stderr


def test_out_dir_that_is_a_file(tmp_path):
    f = tmp_path / "file"
    f.write_text("x")
    r = run_cli("run", str(builtin_scenario_path("fig2-4")), "--out", str(f))
    assert r.returncode == 2 and "not a folder" in r.stderr


def test_help_texts():
    r = run_cli("--help")
    assert r.returncode == 0 and "run" in r.stdout and "reproduce" in r.stdout
    for sub in ("run", "scenarios", "reproduce"):
        r = run_cli(sub, "--help")
        assert r.returncode == 0 and len(r.stdout) > 200


def test_scenarios_verbs(capsys):
    assert main(["scenarios", "list"]) == 0
    assert "fig2-4" in capsys.readouterr().out
    assert main(["scenarios", "keys"]) == 0
    assert "controller.lambda" in capsys.readouterr().out
    assert main(["scenarios", "show", "fig5-5"]) == 0
    assert "wheelbase" in capsys.readouterr().out


def test_import_pgr_is_light():
    code = "import sys, pgr; bad = [m for m in ('matplotlib', 'scipy') if m in sys.modules]; print(','.join(bad))"
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert r.returncode == 0 and r.stdout.strip() == ""


@pytest.mark.slow
def test_reproduce_quick_writes_report(tmp_path):
    assert main(["reproduce", str(tmp_path / "rep"), "--quick"]) == 0
    text = (tmp_path / "rep" / "report.md").read_text()
    assert "| Fig. 5.5: stop point P1 on S1 (mm)" in text
    assert "| Fig. 6.11: closed loop PGR-O + EKF-SLAM reaches the goal" in text
    for fig in ("fig2-2.png", "fig2-4.png", "fig5-5.png", "fig6-11.png", "circle-features.png", "nees.png"):
        assert (tmp_path / "rep" / "figures" / fig).stat().st_size > 20000


def test_analyze_restart_json_contract():
    sc = str(builtin_scenario_path("fig5-5"))
    r = run_cli("analyze", "restart", sc, "--at", "-1.6012", "-0.0885", "1.69", "--json")
    assert r.returncode == 0, r.stderr
    (line,) = r.stdout.strip().splitlines()
    d = json.loads(line)
    assert {"region", "roots", "prediction", "lambda1", "lambda2"} <= set(d)
    assert d["region"] == "III3" and d["prediction"] in ("converges", "second_stop")
    assert all(isinstance(v, float) for v in d["roots"])


def test_analyze_outputs(tmp_path):
    sc = str(builtin_scenario_path("fig5-5"))
    assert main(["analyze", "ftheta", sc, "--centre", "-1.2", "-0.2", "--out", str(tmp_path / "f")]) == 0
    f = json.loads((tmp_path / "f" / "ftheta.json").read_text())
    assert f["region"] == "III3" and len(f["roots"]) >= 2
    assert (tmp_path / "f" / "ftheta.csv").read_text().startswith("theta,F,u1\n")
    assert main(["analyze", "regions", sc, "--out", str(tmp_path / "r"), "--mark", "-1.6", "-0.09", "1.69"]) == 0
    assert json.loads((tmp_path / "r" / "regions.json").read_text())["marks"][0]["region"] == "III3"
    assert main(["analyze", "surfaces", sc, "--out", str(tmp_path / "s"), "--starts", "8"]) == 0
    s = json.loads((tmp_path / "s" / "surfaces.json").read_text())
    assert s["starts"] == 8
    assert main(["analyze", "restart", sc, "--at", "-1.6", "-0.09", "1.69", "--out", str(tmp_path / "q")]) == 0
    q = json.loads((tmp_path / "q" / "restart.json").read_text())
    assert q["simulated_outcome"] in ("converged", "stopped", "timeout")
    for p in ("f/ftheta.png", "r/regions.png", "s/surfaces.png", "q/restart.png"):
        assert (tmp_path / p).stat().st_size > 10000


@pytest.mark.parametrize(
    "args",
    [
        ("analyze", "restart", "@fig2-4", "--at", "1", "1", "0", "--json"),  # unicycle: no turning circle
        ("analyze", "ftheta", "@fig5-5", "--out", "/tmp/pgr-test-x"),  # neither --at nor --centre
        ("analyze", "restart", "@fig5-5", "--at", "1", "x", "0"),
        ("analyze", "restart", "@fig5-5", "--at", "-1.0", "0.0", "0.5", "--json"),  # y sin = 0: no switch
        ("analyze",),
    ],
)
def test_analyze_bad_input_is_one_line(args):
    args = [str(builtin_scenario_path(a[1:])) if a.startswith("@") else a for a in args]
    r = run_cli(*args)
    assert r.returncode == 2, r.stdout
    assert len(r.stderr.strip().splitlines()) == 1, r.stderr
    assert "Traceback" not in r.stderr


def test_passage_run_summary_contract(tmp_path):
    out = tmp_path / "p"
    assert main(["run", str(builtin_scenario_path("table3-4-disturbance")), "--out", str(out)]) == 0
    s = json.loads((out / "summary.json").read_text())
    for key in (
        "cross_track_rmse_m",
        "cross_track_max_m",
        "inside_walls",
        "u1_fluctuation",
        "u2_fluctuation",
        "outcome",
        "final_pose",
        "time",
        "events",
        "band_entry_s",
        "settle_time_s",
    ):
        assert key in s, key
    assert s["outcome"] == "timeout" and s["inside_walls"] is True and s["cross_track_max_m"] < 0.05
    assert s["disturbance"]["seed"] == 1
    header = (out / "trajectory.csv").read_text().splitlines()[0].split(",")
    assert header[:6] == ["t", "x", "y", "theta", "u1", "u2"] and "cross_track" in header
    assert (out / "trajectory.png").stat().st_size > 20000


ATLAS = """
[robot]
model = "car"
wheelbase = 0.256
max_steer = 0.5235987755982988
[controller]
law = "pgr-origin"
n = 2
lambda = 0.5
lambda1 = 0.1
lambda2 = 0.1
[run]
start = [-4.0, 3.0, 2.6]
duration = 20.0
control_period = 0.01
[switching]
strategy = "lambda2"
[atlas]
x = [-3.0, 3.0, 8]
y = [-3.0, 3.0, 8]
theta = [-3.0, 3.0, 6]
"""


def test_atlas_cli_contract(tmp_path):
    sc = tmp_path / "a.toml"
    sc.write_text(ATLAS)
    out = tmp_path / "o"
    assert main(["atlas", str(sc), "--out", str(out), "--no-compare"]) == 0
    s = json.loads((out / "summary.json").read_text())
    for key in ("starts", "converged_fraction", "stopped_fraction", "seconds", "robot_steps_per_second"):
        assert key in s
    assert s["starts"] == 8 * 8 * 6
    from pgr.studies.atlas import load_atlas

    d = load_atlas(out / "atlas.npz")
    assert d["outcome"].shape == (8, 8, 6) and d["params"]["gains"]["lambda2"] == 0.1
    for f in ("outcome_maps.png", "fraction_vs_heading.png"):
        assert (out / f).stat().st_size > 10000


@pytest.mark.parametrize(
    "old, new, expected",
    [
        ("x = [-3.0, 3.0, 8]", "x = [3.0, -3.0, 8]", "inverted grid"),
        ("x = [-3.0, 3.0, 8]", "x = [-3.0, 3.0, 0]", "empty grid"),
        ("x = [-3.0, 3.0, 8]", "x = [1.0, 1.0, 8]", "zero resolution"),
        ("x = [-3.0, 3.0, 8]", "x = [-3.0, 3.0, 800000000]", "GiB"),
        ("[atlas]", "[atlass]", "did you mean 'atlas'?"),
    ],
)
def test_atlas_bad_input_is_one_line(tmp_path, old, new, expected):
    sc = tmp_path / "a.toml"
    sc.write_text(ATLAS.replace(old, new))
    r = run_cli("atlas", str(sc), "--out", str(tmp_path / "o"))
    assert r.returncode == 2 and len(r.stderr.strip().splitlines()) == 1 and expected in r.stderr, r.stderr


def test_atlas_unreachable_scheduler_writes_nothing(tmp_path):
    pytest.importorskip("distributed")
    sc = tmp_path / "a.toml"
    sc.write_text(ATLAS)
    out = tmp_path / "never"
    r = run_cli("atlas", str(sc), "--out", str(out), "--scheduler", "tcp://127.0.0.1:9", "--connect-timeout", "2")
    assert r.returncode == 2 and "cannot reach the Dask scheduler" in r.stderr
    assert not out.exists()


def test_bench_json_contract():
    r = run_cli("bench", "--json", "--starts", "4000", "--horizon", "2", "--repeats", "2")
    assert r.returncode == 0, r.stderr
    d = json.loads(r.stdout)
    # each engine run between two measurements of the limit: one ratio a run, the reported one their median
    assert d["repeats"] == 2
    if d["engine_kind"] == "c":
        rs = d["ratios_engine_limit_cpu"]
        assert len(rs) == 2 and all(r > 0 for r in rs) and d["ratio_engine_limit_cpu"] == pytest.approx(sum(rs) / 2)
    assert {"engine", "numpy", "single"} <= set(d) and all(d[k] > 0 for k in ("engine", "numpy", "single"))
    # the limit (the bare vectorised step) beside them, timed in the same run (None without the C kernel)
    assert "limit" in d and (d["limit"] is None if d["engine_kind"] == "numpy" else d["limit"] > 0)
    # which build of the kernel ran: 8 lanes (explicit AVX-512 vectors) or 1 (per-robot lines gcc vectorises)
    assert d["kernel_lanes"] is None if d["engine_kind"] == "numpy" else d["kernel_lanes"] in (1, 4, 8)
