"""The lean install: the base needs neither Dask nor rosbags; a command whose extra is missing says
which one in one line; ``pgr --version``; the wheel and sdist install and run (``.ci/smoke-wheel``)."""

from __future__ import annotations

import os
import subprocess
import sys
import tomllib
from pathlib import Path

import pytest

from pgr.app.cli import main, version
from pgr.app.config.scenario import builtin_scenario_path
from support import ROOT

SRC = ROOT / "src"


def _missing(monkeypatch, *modules: str) -> None:
    """Make ``import M`` fail for each module (and its submodules) as if it were not installed."""
    for m in list(sys.modules):
        if any(m == name or m.startswith(name + ".") for name in modules):
            monkeypatch.delitem(sys.modules, m)
    for name in modules:
        monkeypatch.setitem(sys.modules, name, None)  # import raises ImportError


@pytest.mark.parametrize(
    "argv, line",
    [
        (["export", "RUN", "--out", "BAG"], "pgr export needs the 'ros' extra: pip install 'pgr-regulator[ros]'"),
        (
            ["slam", "rosbag", "BAG", "--out", "OUT"],
            "pgr slam rosbag needs the 'ros' extra: pip install 'pgr-regulator[ros]'",
        ),
        (
            ["atlas", "SCENARIO", "--out", "OUT", "--scheduler", "tcp://127.0.0.1:1"],
            "pgr atlas --scheduler needs the 'cluster' extra: pip install 'pgr-regulator[cluster]'",
        ),
    ],
    ids=["export", "slam-rosbag", "atlas-scheduler"],
)
def test_a_missing_extra_is_one_line(monkeypatch, capsys, tmp_path, argv, line):
    _missing(monkeypatch, "rosbags", "distributed", "dask")
    run = tmp_path / "run"
    sc = str(builtin_scenario_path("atlas-fig5-2"))
    argv = [
        {"RUN": str(run), "BAG": str(tmp_path / "bag"), "OUT": str(tmp_path / "o"), "SCENARIO": sc}.get(a, a)
        for a in argv
    ]
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert err == f"pgr: error: {line}\n"
    assert not (tmp_path / "bag").exists() and not (tmp_path / "o").exists()  # refused before any work


def test_the_extras_cover_the_optional_imports():
    """Each extra names what its message says, and the base dependencies hold neither Dask nor rosbags."""
    meta = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]
    assert meta["name"] == "pgr-regulator" and meta["scripts"] == {"pgr": "pgr.app.cli:main"}
    base = " ".join(meta["dependencies"])
    assert "dask" not in base and "rosbags" not in base
    extras = meta["optional-dependencies"]
    assert any(d.startswith("dask[distributed]") for d in extras["cluster"])
    assert any(d.startswith("rosbags") for d in extras["ros"])
    assert {"compare", "smoothing", "test"} <= set(extras)
    # the test extra pulls everything: the whole suite runs after pip install -e ".[test]"
    test = {d.split(">")[0].split("[")[0] for d in extras["test"]}
    for name in ("cluster", "ros", "compare", "smoothing"):
        assert {d.split(">")[0].split("[")[0] for d in extras[name]} <= test, name
    assert {"mcap", "mcap-ros2-support", "pyyaml", "build"} <= test


def test_base_commands_need_no_extra(tmp_path):
    """With Dask, distributed and rosbags unimportable (an import hook in a fresh interpreter),
    ``import pgr``, ``pgr --version``, ``pgr scenarios list`` and ``pgr run`` work and import none of them."""
    code = f"""
import sys
BLOCKED = ("dask", "distributed", "rosbags")
class Block:
    def find_spec(self, name, path=None, target=None):
        if name.split(".")[0] in BLOCKED:
            raise ModuleNotFoundError(f"No module named {{name!r}} (blocked)", name=name)
        return None
sys.meta_path.insert(0, Block())
import pgr
from pgr.app.cli import main, version
assert version() == pgr.__version__
assert main(["scenarios", "list"]) == 0
assert main(["run", {str(builtin_scenario_path("fig2-4"))!r}, "--out", {str(tmp_path / "r")!r}]) == 0
assert main(["export", {str(tmp_path / "r")!r}, "--out", {str(tmp_path / "b")!r}]) == 2
loaded = sorted(m for m in sys.modules if m.split(".")[0] in BLOCKED)
assert not loaded, loaded
print("ok")
"""
    env = {**os.environ, "PYTHONPATH": str(SRC), "MPLBACKEND": "Agg"}
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env, timeout=300)
    assert r.returncode == 0, r.stderr
    assert r.stdout.strip().endswith("ok")
    assert (
        r.stderr.strip().splitlines()[-1]
        == "pgr: error: pgr export needs the 'ros' extra: pip install 'pgr-regulator[ros]'"
    )
    assert (tmp_path / "r" / "trajectory.png").is_file()


def test_version_from_the_installed_metadata(monkeypatch, capsys):
    import importlib.metadata as md

    import pgr

    def not_installed(name):
        assert name == "pgr-regulator"
        raise md.PackageNotFoundError(name)

    monkeypatch.setattr(md, "version", not_installed)
    assert version() == pgr.__version__  # a source tree: the package's own version
    monkeypatch.setattr(md, "version", lambda name: "9.8.7")
    assert version() == "9.8.7"
    with pytest.raises(SystemExit) as e:
        main(["--version"])
    assert e.value.code == 0 and capsys.readouterr().out == "pgr 9.8.7\n"


@pytest.mark.slow
def test_wheel_and_sdist_install_and_run_in_a_fresh_venv():
    """``.ci/smoke-wheel``: python -m build, each artifact into a fresh venv with the base dependencies
    from the registry, pgr --version, pgr run of a shipped scenario, the package data, the one-line
    refusal of pgr export. Skipped when the registry cannot be reached (exit 77)."""
    r = subprocess.run(["bash", str(ROOT / ".ci" / "smoke-wheel")], capture_output=True, text=True, timeout=1500)
    if r.returncode == 77:
        pytest.skip("the package registry cannot be reached")
    assert r.returncode == 0, r.stdout[-3000:] + r.stderr[-3000:]
    assert "wheel: ok" in r.stdout and "sdist: ok" in r.stdout and r.stdout.rstrip().endswith("smoke-wheel: ok")


def test_pgr_is_imported_from_this_checkout():
    """An older install under the former distribution name ``pgr`` (``pip install -e .`` before the
    rename) would put its own source folder on sys.path beside this one: the suite would then test
    that code. Remove it with ``pip uninstall pgr`` (the new name is ``pgr-regulator``)."""
    import pgr

    here = Path(pgr.__file__).resolve()
    assert here.is_relative_to(SRC), (
        f"pgr is imported from {here.parent}, not from {SRC / 'pgr'}: another install shadows this checkout "
        "(pip uninstall pgr, then pip install -e '.[test]')"
    )
