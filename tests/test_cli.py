import csv
import json
import subprocess
import sys

import pytest

from pgr.cli import main
from pgr.scenarios import builtin_scenario_path


def run_cli(*args):
    return subprocess.run(
        [sys.executable, "-m", "pgr.cli", *args], capture_output=True, text=True, timeout=120
    )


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


def test_bad_scenario_exits_2_with_one_line(tmp_path):
    p = tmp_path / "bad.toml"
    p.write_text(
        builtin_scenario_path("fig2-4").read_text().replace("lambda1 = 0.1", "lambda1 = -3")
    )
    r = run_cli("run", str(p), "--out", str(tmp_path / "o"))
    assert r.returncode == 2
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1, r.stderr
    assert "bad.toml" in lines[0] and "lambda1 = -3" in lines[0] and "allowed" in lines[0]
    assert "Traceback" not in r.stderr


@pytest.mark.parametrize(
    "args",
    [("run", "/nonexistent.toml", "--out", "/tmp/x"), ("run",), ("frobnicate",),
     ("run", "x.toml")],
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
    code = (
        "import sys, pgr; bad = [m for m in ('matplotlib', 'scipy') if m in sys.modules]; "
        "print(','.join(bad))"
    )
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert r.returncode == 0 and r.stdout.strip() == ""


def test_reproduce_quick_writes_report(tmp_path):
    assert main(["reproduce", str(tmp_path / "rep"), "--quick"]) == 0
    text = (tmp_path / "rep" / "report.md").read_text()
    assert "| Fig. 5.5: stop point P1 on S1 (mm)" in text
    for fig in ("fig2-2.png", "fig2-4.png", "fig5-5.png"):
        assert (tmp_path / "rep" / "figures" / fig).stat().st_size > 20000


def test_readme_documents_every_scenario_key_and_ci_runs_its_test_command():
    from pathlib import Path

    from pgr.scenarios import SCHEMA

    root = Path(__file__).resolve().parents[1]
    readme = (root / "README.md").read_text()
    for table, keys in SCHEMA.items():
        for k in keys:
            assert f"`{table + '.' if table else ''}{k}`" in readme, k
    ci = (root / ".ci" / "run").read_text()
    cmd = 'pip install -e ".[test]" && python -m pytest -n 2'
    assert cmd in ci and cmd in readme
