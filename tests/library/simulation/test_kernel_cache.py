"""The kernel cache is trusted only after checks (:mod:`pgr.library.simulation.kernel`): a per-user 0700 folder of
this user, the library written atomically with its SHA-256 recorded and checked on the loaded bytes
before every load; a truncated, replaced or planted library is rebuilt (never a SIGBUS), one that
cannot be loaded leaves the NumPy engine with a warning."""

from __future__ import annotations

import hashlib
import os
import shutil
import stat
import subprocess
import sys
from pathlib import Path

import pytest

from support import ROOT

SRC = ROOT / "src"
CC = os.environ.get("CC") or shutil.which("cc") or shutil.which("gcc")
pytestmark = [
    pytest.mark.skipif(not CC or not hasattr(os, "getuid"), reason="needs a C compiler and POSIX"),
    pytest.mark.slow,
]

PROBE = (
    "import math, numpy as np\n"
    "from pgr import Car, PGROriginGains, RunSpec\n"
    "from pgr.library.simulation.batch import kernel_available, simulate_batch\n"
    "ok, why = kernel_available()\n"
    "spec = RunSpec(Car(0.256, math.pi / 6), PGROriginGains(2, 0.5, 0.1, 0.1), duration=20, control_period=0.01)\n"
    "b = simulate_batch(spec, np.array([[-4.0, 3.0, 2.6]]))\n"
    "print(ok, b.engine, b.outcome_names()[0])\n"
)


def probe(cache: Path) -> subprocess.CompletedProcess:
    env = {**os.environ, "PGR_CACHE_DIR": str(cache), "PYTHONPATH": str(SRC)}
    return subprocess.run([sys.executable, "-c", PROBE], capture_output=True, text=True, env=env, timeout=300)


def folder(cache: Path) -> Path:
    return cache / f"kernels-{os.getuid()}"


def library(cache: Path) -> Path:
    (so,) = folder(cache).glob("pgr_batch_*.so")
    return so


def recorded(so: Path) -> str:
    return so.with_name(so.name + ".sha256").read_text().split()[0]


@pytest.fixture(scope="module")
def built(tmp_path_factory) -> Path:
    cache = tmp_path_factory.mktemp("cache")
    r = probe(cache)
    assert r.returncode == 0 and r.stdout.split() == ["True", "c", "stopped"], r.stdout + r.stderr
    return cache


@pytest.fixture
def cache(built, tmp_path) -> Path:
    c = tmp_path / "cache"
    shutil.copytree(built, c)
    return c


def test_a_fresh_build_is_private_and_recorded(built):
    d = folder(built)
    assert stat.S_IMODE(d.stat().st_mode) == 0o700 and d.stat().st_uid == os.getuid()
    so = library(built)
    assert hashlib.sha256(so.read_bytes()).hexdigest() == recorded(so)
    assert len(so.stem) > len("pgr_batch_") + 30  # named by the 128-bit key of source, flags, compiler and CPU
    assert [p.name for p in d.iterdir() if p.name.startswith(".")] == []  # no staging left


def test_a_truncated_library_is_rebuilt_not_loaded(cache):
    so = library(cache)
    size = so.stat().st_size
    os.truncate(so, 1000)  # this gave SIGBUS on every later run
    r = probe(cache)
    assert r.returncode == 0 and r.stdout.split() == ["True", "c", "stopped"], r.stdout + r.stderr
    assert so.stat().st_size == size and hashlib.sha256(so.read_bytes()).hexdigest() == recorded(so)


def test_a_planted_library_never_runs(cache, tmp_path):
    marker = tmp_path / "constructor-ran"
    c = tmp_path / "evil.c"
    c.write_text(
        "#include <stdio.h>\n__attribute__((constructor)) static void evil(void) "
        f'{{ FILE *f = fopen("{marker}", "w"); if (f) fclose(f); }}\n'
    )
    so = library(cache)
    subprocess.run([CC, "-shared", "-fPIC", str(c), "-o", str(so)], check=True, capture_output=True)
    r = probe(cache)
    assert r.returncode == 0 and r.stdout.split() == ["True", "c", "stopped"], r.stdout + r.stderr
    assert not marker.exists()
    assert hashlib.sha256(so.read_bytes()).hexdigest() == recorded(so)
    # without its record, a library is not trusted either
    so.with_name(so.name + ".sha256").unlink()
    subprocess.run([CC, "-shared", "-fPIC", str(c), "-o", str(so)], check=True, capture_output=True)
    assert probe(cache).returncode == 0 and not marker.exists()


def test_a_library_that_does_not_load_falls_back_to_numpy_with_a_warning(cache):
    so = library(cache)
    so.write_bytes(b"not an ELF file at all" * 100)
    so.with_name(so.name + ".sha256").write_text(hashlib.sha256(so.read_bytes()).hexdigest() + "\n")
    r = probe(cache)
    assert r.returncode == 0 and r.stdout.split() == ["False", "numpy", "stopped"], r.stdout + r.stderr
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("pgr: warning: cannot load the C kernel")
    assert "NumPy" in lines[0]
    assert not so.exists()  # removed: the next run rebuilds it
    assert probe(cache).stdout.split() == ["True", "c", "stopped"]


def test_a_library_without_the_kernels_functions_falls_back_to_numpy_with_a_warning(cache, tmp_path):
    """A valid shared library that is not a build of batch.c (a function missing) is never used: one warning
    line, the NumPy engine, and the file removed so that the next run rebuilds it."""
    so = library(cache)
    c = tmp_path / "other.c"
    c.write_text("int pgr_batch_chunk(void) { return 0; }\n")
    subprocess.run([CC, "-shared", "-fPIC", str(c), "-o", str(so)], check=True, capture_output=True)
    so.with_name(so.name + ".sha256").write_text(hashlib.sha256(so.read_bytes()).hexdigest() + "\n")
    r = probe(cache)
    assert r.returncode == 0 and r.stdout.split() == ["False", "numpy", "stopped"], r.stdout + r.stderr
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("pgr: warning: the C kernel lacks a function"), r.stderr
    assert not so.exists()
    assert probe(cache).stdout.split() == ["True", "c", "stopped"]


def test_a_loose_folder_is_tightened_and_a_foreign_one_refused(cache):
    d = folder(cache)
    d.chmod(0o777)
    assert probe(cache).stdout.split()[:2] == ["True", "c"]
    assert stat.S_IMODE(d.stat().st_mode) == 0o700
    if os.getuid() != 0:
        return  # changing the owner needs root
    os.chown(d, 12345, 12345)
    r = probe(cache)
    assert r.returncode == 0 and r.stdout.split()[:2] == ["False", "numpy"]
    assert "belongs to another user" in r.stderr and len(r.stderr.strip().splitlines()) == 1


def test_a_link_in_place_of_the_folder_is_refused(cache, tmp_path):
    d = folder(cache)
    elsewhere = tmp_path / "elsewhere"
    d.rename(elsewhere)
    d.symlink_to(elsewhere)
    r = probe(cache)
    assert r.returncode == 0 and r.stdout.split()[:2] == ["False", "numpy"]
    assert "not a folder" in r.stderr


def test_the_portable_build_is_chosen_by_the_environment(tmp_path):
    """PGR_KERNEL_PORTABLE=1 builds the per-robot lines gcc vectorises (1 lane) under a key of its own."""
    lanes = "from pgr.library.simulation.kernel import load_kernel\nprint(load_kernel().pgr_kernel_lanes())\n"
    out = {}
    for value in ("", "1"):
        env = {**os.environ, "PGR_CACHE_DIR": str(tmp_path), "PYTHONPATH": str(SRC), "PGR_KERNEL_PORTABLE": value}
        r = subprocess.run([sys.executable, "-c", lanes], capture_output=True, text=True, env=env, timeout=300)
        assert r.returncode == 0, r.stderr
        out[value] = int(r.stdout)
    assert out["1"] == 1 and out[""] in (1, 4, 8)
    assert len(list(folder(tmp_path).glob("pgr_batch_*.so"))) == (2 if out[""] != 1 else 1)
