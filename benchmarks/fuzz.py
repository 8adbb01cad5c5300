"""Soak test: ``python benchmarks/fuzz.py --cases N [--processes M] [--seed S]``.

Runs N generated cases in this process through the CLI's entry point (:func:`pgr.app.cli.main`), and M
more (default: N / 50, at least 20) as real ``python -m pgr.app.cli`` processes that get SIGTERM or
SIGINT at a random moment, or race a second writer to the same folder. Prints the tally by class
and the first examples of every class that is a failure; exit code 1 if there is any.

The cases (seeded, so a tally can be reproduced):

* ``scenario``: a shipped scenario (duration capped at 5 s, the atlas grid at 2 x 2 x 2) with one to
  three mutations (a key set to a hostile value, deleted, misspelt, a table replaced), run with
  ``pgr run`` or ``pgr atlas``;
* ``mission``: the example mission cut to two pipes, mutated the same way;
* ``cli``: a command (run, atlas, compare, analyze, bench, mission, slam, export, scenarios) and
  options drawn from a vocabulary with hostile values (``-1``, ``0``, ``1e999``, ``nan``,
  ``-8.12e-2``, text, missing values, unknown options);
* ``data``: a 20 s copy of MRCLAM robot 1 (when the data are there) with lines changed (time going
  back, repeated stamps, huge speeds, garbage, truncation), through ``pgr slam mrclam``;
* the ``--out`` of every writing case is one of: new, a previous pgr result (with a file of its
  own: it must be kept whole when the command fails and gone when it succeeds), a file, a folder
  pgr did not write (its file must survive), a path under a file.

Classes: ``clear error`` (exit 2 and one ``pgr: error:`` line), ``ran`` (exit 0, or 1 for a
mission that failed a goal), ``interrupted, result kept`` (a process stopped by a signal that left
the previous result whole), ``interrupted before start`` (the process died by the signal: it came
while ``main`` had no handlers set, Python still importing pgr or ``main`` already returned, so
Python's default applied: a KeyboardInterrupt traceback or death by SIGTERM; the folder must hold
the old result or the new one whole), and the failures: ``traceback`` (an exception out of ``main``, or a
traceback on stderr), ``unclear error`` (exit 2 without exactly one error line), ``hang`` (over the
time-out), ``crash`` (a process killed by another signal, or an unexpected exit code), ``wrong
result`` (exit 0 but a summary with no finite final pose), ``data lost`` (a previous result changed
by a failed command, a precious file gone, an old run's file mixed into a new one, or a partial or
staging file left behind).
"""

from __future__ import annotations

import argparse
import contextlib
import io
import json
import math
import os
import random
import shutil
import signal
import subprocess
import sys
import tempfile
import time
import tomllib
import traceback
from collections import Counter, defaultdict
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "src"))

from pgr.app.cli import main  # noqa: E402
from pgr.app.config.scenario import builtin_scenario_path, builtin_scenarios  # noqa: E402

DATA = Path(os.environ.get("PGR_DATA_DIR", ROOT.parent / "shared" / "data"))
MR = DATA / "mrclam" / "MRCLAM_Dataset6"
FAILURES = ("traceback", "unclear error", "hang", "crash", "wrong result", "data lost")

HOSTILE = [
    0,
    -1,
    1,
    2,
    3,
    0.5,
    -0.0,
    1e-300,
    5e-324,
    1e-9,
    1e308,
    -1e308,
    1e17,
    1e7,
    math.nan,
    math.inf,
    -math.inf,
    "",
    "x",
    "=1+1",
    "car",
    "pgr-origin",
    "lambda2",
    True,
    False,
    [],
    [1],
    [1, 2],
    [1, 2, 3],
    [math.nan, 0, 0],
    [1e308, 1e308, 1],
    [0, 0, 1e17],
    [-1.0, 1.0, 0],
    [5.0, -5.0, 3],
    [0.0, 1.0, 10**9],
    {},
    2**63,
    -(2**63),
    10**20,
]
TOKENS = ["-1", "0", "1", "2", "1e999", "nan", "inf", "-inf", "-8.12e-2", "1e-300", "x", "", "--", "-", "=1", "٣"]


# -- TOML ---------------------------------------------------------------------------------------------


def _val(v) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, str):
        return json.dumps(v)
    if isinstance(v, float):
        return "nan" if math.isnan(v) else ("inf" if v == math.inf else "-inf" if v == -math.inf else repr(v))
    if isinstance(v, int):
        return str(v)
    if isinstance(v, list):
        return "[" + ", ".join(_val(x) for x in v) + "]"
    if isinstance(v, dict):
        return "{" + ", ".join(f"{json.dumps(k)} = {_val(x)}" for k, x in v.items()) + "}"
    raise TypeError(type(v))


def to_toml(d: dict) -> str:
    """A TOML document of ``d`` (tables, arrays of tables, values; nan and inf as TOML writes them)."""
    out = []
    for k, v in d.items():
        if not isinstance(v, dict) and not (isinstance(v, list) and v and all(isinstance(x, dict) for x in v)):
            out.append(f"{json.dumps(k)} = {_val(v)}")
    for k, v in d.items():
        if isinstance(v, dict):
            out.append(f"[{json.dumps(k)}]")
            out += [f"{json.dumps(a)} = {_val(b)}" for a, b in v.items()]
        elif isinstance(v, list) and v and all(isinstance(x, dict) for x in v):
            for x in v:
                out.append(f"[[{json.dumps(k)}]]")
                out += [f"{json.dumps(a)} = {_val(b)}" for a, b in x.items()]
    return "\n".join(out) + "\n"


def mutate(doc: dict, rng: random.Random, n: int) -> list[str]:
    """``n`` mutations of a parsed TOML document, in place; returns what was done."""
    done = []
    for _ in range(n):
        tables = [k for k, v in doc.items() if isinstance(v, dict)]
        arrays = [k for k, v in doc.items() if isinstance(v, list) and v and all(isinstance(x, dict) for x in v)]
        op = rng.random()
        if tables and op < 0.55:  # set a key of a table
            t = rng.choice(tables + arrays)
            tab = doc[t] if isinstance(doc[t], dict) else rng.choice(doc[t])
            key = rng.choice(list(tab) or ["x"])
            tab[key] = rng.choice(HOSTILE)
            done.append(f"{t}.{key} = {tab[key]!r}")
        elif tables and op < 0.65:  # delete a key
            t = rng.choice(tables)
            if doc[t]:
                key = rng.choice(list(doc[t]))
                del doc[t][key]
                done.append(f"del {t}.{key}")
        elif tables and op < 0.75:  # misspell a key
            t = rng.choice(tables)
            if doc[t]:
                key = rng.choice(list(doc[t]))
                doc[t][key[:-1] or "z"] = doc[t].pop(key)
                done.append(f"rename {t}.{key}")
        elif op < 0.82:  # an unknown table or top-level key
            name = rng.choice(["extra", "atlass", "run ", "robot.x", "name"])
            doc[name] = rng.choice([{}, {"x": 1}, 1, "x"])
            done.append(f"add {name}")
        elif tables and op < 0.9:  # a table replaced by a value, or deleted
            t = rng.choice(tables)
            if rng.random() < 0.5:
                del doc[t]
                done.append(f"del [{t}]")
            else:
                doc[t] = rng.choice(HOSTILE)
                done.append(f"[{t}] = {doc[t]!r}")
        elif tables:  # a list element
            t = rng.choice(tables)
            lists = [k for k, v in doc[t].items() if isinstance(v, list) and v]
            if lists:
                key = rng.choice(lists)
                i = rng.randrange(len(doc[t][key]))
                doc[t][key][i] = rng.choice(HOSTILE[:20])
                done.append(f"{t}.{key}[{i}] = {doc[t][key][i]!r}")
    return done


# -- cases --------------------------------------------------------------------------------------------


class Env:
    """The files the cases share: base scenarios, mission, a previous result, the MRCLAM copy."""

    def __init__(self, root: Path, rng: random.Random) -> None:
        self.root = root
        self.rng = rng
        self.scenarios = {}
        for name in builtin_scenarios():
            d = tomllib.loads(builtin_scenario_path(name).read_text())
            run = d.get("run", {})
            if "duration" in run:
                run["duration"] = min(float(run["duration"]), 5.0)
                run["control_period"] = min(float(run.get("control_period", 0.01)), run["duration"])
            if "atlas" in d:
                for ax in ("x", "y", "theta"):
                    if ax in d["atlas"]:
                        d["atlas"][ax][2] = 2
            if "estimator" in d:
                run["duration"] = min(run["duration"], 3.0)
            self.scenarios[name] = d
        m = tomllib.loads((ROOT / "examples" / "landfill_survey.toml").read_text())
        m["pipes"] = m["pipes"][:2]
        m["mission"]["goal_timeout"] = 15.0
        m["mission"]["duration"] = 30.0
        self.mission = m
        self.previous = root / "previous"
        sc = root / "prev.toml"
        sc.write_text(to_toml(self.scenarios["fig2-4"]))
        with contextlib.redirect_stdout(io.StringIO()):
            code = main(["run", str(sc), "--out", str(self.previous), "--no-figure"])
        assert code == 0, "the previous result could not be made"
        (self.previous / "old-only.txt").write_text("a file only the previous run has\n")
        self.mrclam = None
        if (MR / "Barcodes.dat").is_file():
            self.mrclam = root / "mrclam"
            self.mrclam.mkdir()
            for f in ("Barcodes.dat", "Landmark_Groundtruth.dat"):
                shutil.copy(MR / f, self.mrclam / f)
            t_end = None
            for f in ("Odometry", "Measurement", "Groundtruth"):
                lines = (MR / f"Robot1_{f}.dat").read_text().splitlines(keepends=True)
                t_end = t_end or float(lines[4].split()[0]) + 20.0
                keep = lines[:4] + [ln for ln in lines[4:] if float(ln.split()[0]) <= t_end]
                (self.mrclam / f"Robot1_{f}.dat").write_text("".join(keep))

    def out_state(self, case: Path) -> tuple[str, Path]:
        """An --out for a writing case, and its kind."""
        kind = self.rng.choice(["new", "new", "previous", "previous", "file", "foreign", "under-file"])
        out = case / "out"
        if kind == "previous":
            shutil.copytree(self.previous, out)
        elif kind == "file":
            out.write_text("a file\n")
        elif kind == "foreign":
            out.mkdir()
            (out / "thesis.tex").write_text("precious\n")
        elif kind == "under-file":
            (case / "f").write_text("a file\n")
            out = case / "f" / "out"
        return kind, out


def snapshot(folder: Path) -> dict[str, bytes] | None:
    if not folder.is_dir():
        return None
    return {str(p.relative_to(folder)): p.read_bytes() for p in sorted(folder.rglob("*")) if p.is_file()}


def scenario_case(env: Env, case: Path) -> tuple[list[str], str]:
    rng = env.rng
    name = rng.choice(list(env.scenarios))
    doc = json.loads(json.dumps(env.scenarios[name]))  # a deep copy (no nan in the bases)
    what = mutate(doc, rng, rng.randint(0, 3))
    sc = case / "s.toml"
    sc.write_text(to_toml(doc))
    cmd = "atlas" if "atlas" in doc and rng.random() < 0.5 else "run"
    extra = ["--no-figure"] if cmd == "run" else ["--no-figures", "--no-compare"]
    if rng.random() < 0.02:
        extra = []  # now and then with the figures
    return [cmd, str(sc), "--out", "{out}", *extra], f"scenario {name}: {'; '.join(what) or 'as shipped'}"


def mission_case(env: Env, case: Path) -> tuple[list[str], str]:
    doc = json.loads(json.dumps(env.mission))
    what = mutate(doc, env.rng, env.rng.randint(1, 3))
    p = case / "m.toml"
    p.write_text(to_toml(doc))
    return ["mission", str(p), "--out", "{out}", "--no-figure"], f"mission: {'; '.join(what)}"


def cli_case(env: Env, case: Path) -> tuple[list[str], str]:
    rng = env.rng
    sc = str(case / "s.toml")
    (case / "s.toml").write_text(to_toml(env.scenarios[rng.choice(["fig5-5", "fig2-4", "atlas-fig5-2"])]))

    def num():
        return rng.choice(TOKENS + [str(rng.uniform(-10, 10)), str(rng.randint(-5, 5))])

    forms = [
        lambda: ["analyze", "restart", sc, "--at", num(), num(), num(), *rng.choice([[], ["--json"]])],
        lambda: ["analyze", "ftheta", sc, "--out", "{out}", rng.choice(["--at", "--centre"]), num(), num(), num()],
        lambda: ["analyze", "regions", sc, "--out", "{out}", "--mark", *[num() for _ in range(rng.randint(0, 5))]],
        lambda: ["analyze", "surfaces", sc, "--out", "{out}", "--starts", rng.choice(["0", "-1", "1", "2", "x"])],
        lambda: ["atlas", sc, "--out", "{out}", "--no-figures", rng.choice(["--threads", "--chunk-starts"]), num()],
        lambda: [
            "atlas",
            sc,
            "--out",
            "{out}",
            "--connect-timeout",
            num(),
            "--scheduler",
            rng.choice(["", "x", "tls://"]),
        ],
        lambda: [
            "bench",
            "--starts",
            rng.choice(["0", "-4", "x", "1e999", "1"]),
            "--horizon",
            rng.choice(["0", "-1", "0.05"]),
        ],
        lambda: ["mission", sc, "--out", "{out}", "--frames", num()],
        lambda: ["compare", sc, "--out", "{out}", "--no-figures", rng.choice(["--threads", "--controllers"]), num()],
        lambda: [
            "scenarios",
            rng.choice(["list", "show", "path", "keys", "frobnicate"]),
            rng.choice(["fig5-5", "nope", ""]),
        ],
        lambda: [
            "slam",
            rng.choice(["mrclam", "victoria-park", "rosbag"]),
            str(case),
            "--out",
            "{out}",
            "--robot",
            num(),
        ],
        lambda: ["export", str(env.previous), "--out", "{out}"],
        lambda: ["export", str(case), "--out", "{out}"],
        lambda: ["run", sc, "--out", "{out}", rng.choice(["--no-figure", "--bogus", "-x"])],
        lambda: [rng.choice(["run", "atlas", "analyze", "", "frobnicate", "--version", "-h"])],
        lambda: [rng.choice(TOKENS) for _ in range(rng.randint(0, 4))],
    ]
    argv = rng.choice(forms)()
    return argv, "cli: " + " ".join(a if a else "''" for a in argv)


def data_case(env: Env, case: Path) -> tuple[list[str], str]:
    rng = env.rng
    d = case / "mr"
    shutil.copytree(env.mrclam, d)
    what = []
    for _ in range(rng.randint(1, 3)):
        f = d / f"Robot1_{rng.choice(['Odometry', 'Measurement', 'Groundtruth'])}.dat"
        lines = f.read_text().splitlines(keepends=True)
        if len(lines) < 6:
            continue
        i = rng.randrange(4, len(lines))
        parts = lines[i].split()
        op = rng.choice(["back", "dup", "speed", "garbage", "truncate", "nan", "swap", "far", "empty"])
        if op == "back":
            parts[0] = str(float(parts[0]) - rng.choice([0.5, 50.0, 5e4, 1e9]))
        elif op == "dup":
            lines.insert(i, lines[i])
        elif op == "speed" and len(parts) > 1:
            parts[1] = rng.choice(["1e6", "-1e6", "1e308", "inf"])
        elif op == "garbage":
            lines.insert(i, rng.choice(["x y z\n", "\x00\x01\n", "1 2\n", "1e999 1 1 1\n"]))
        elif op == "truncate":
            cut = "".join(lines)[: rng.randrange(1, len("".join(lines)))]
            f.write_text(cut)
            what.append(f"{f.name}: truncated at {len(cut)} chars")
            continue
        elif op == "nan":
            parts[rng.randrange(len(parts))] = "nan"
        elif op == "swap" and i + 1 < len(lines):
            lines[i], lines[i + 1] = lines[i + 1], lines[i]
        elif op == "far":
            parts[0] = str(float(parts[0]) + rng.choice([100.0, 1e6]))
        elif op == "empty":
            lines = lines[:4]
        if op in ("back", "speed", "nan", "far") and parts:
            lines[i] = " ".join(parts) + "\n"
        f.write_text("".join(lines))
        what.append(f"{f.name}: {op} at line {i + 1}")
    assoc = rng.choice(["known", "unknown"])
    return ["slam", "mrclam", str(d), "--robot", "1", "--association", assoc, "--out", "{out}", "--no-figure"], (
        "data: " + "; ".join(what)
    )


# -- running and judging --------------------------------------------------------------------------------


class Hang(BaseException):
    pass


def _alarm(signum, frame):
    raise Hang()


def judge_folder(kind: str, out: Path, before: dict | None, code: int) -> str | None:
    """A ``data lost`` reason, or None."""
    parent = out.parent
    left = [p.name for p in parent.iterdir() if p.name.startswith(f".{out.name}.pgr-")] if parent.is_dir() else []
    if left:
        return f"left behind: {left}"
    if kind == "previous":
        now = snapshot(out)
        if code not in (0, 1) and now != before:
            return "a failed command changed the previous result"
        if code in (0, 1) and now is not None and "old-only.txt" in now:
            return "a file of the older run mixed into the new result"
        if code in (0, 1) and now is not None and ".pgr-output" not in now:
            return "the new result has no marker"
    if kind == "foreign" and not (out / "thesis.tex").is_file():
        return "a folder pgr did not write lost its file"
    if kind == "file" and not out.is_file():
        return "a file given as --out was removed"
    return None


def judge_result(out: Path, code: int, argv: list[str]) -> str | None:
    """A ``wrong result`` reason for a run that says it succeeded, or None."""
    if code != 0 or not argv or argv[0] != "run":
        return None
    s = out / "summary.json"
    if not s.is_file():
        return "exit 0 and no summary.json"
    d = json.loads(s.read_text())
    fp = d.get("final_pose")
    if not isinstance(fp, list) or not all(isinstance(v, float | int) and math.isfinite(v) for v in fp):
        return f"final_pose {fp!r}"
    return None


def run_in_process(argv: list[str], timeout: float) -> tuple[str, int | None, str, str]:
    """(class, exit code, stderr, detail) of one call of main."""
    err, outbuf = io.StringIO(), io.StringIO()
    old = signal.signal(signal.SIGALRM, _alarm)
    signal.setitimer(signal.ITIMER_REAL, timeout)
    code = None
    try:
        with contextlib.redirect_stderr(err), contextlib.redirect_stdout(outbuf):
            try:
                code = main(argv)
            except SystemExit as exc:
                code = exc.code if isinstance(exc.code, int) else (0 if exc.code is None else 2)
    except Hang:
        return "hang", None, err.getvalue(), f"over {timeout:g} s"
    except BaseException as exc:  # noqa: BLE001 (that is what is counted)
        tb = traceback.format_exc(limit=-3)
        return "traceback", None, err.getvalue(), f"{type(exc).__name__}: {exc} | {tb.splitlines()[-3:]}"
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0)
        signal.signal(signal.SIGALRM, old)
    text = err.getvalue()
    lines = [ln for ln in text.strip().splitlines() if not ln.startswith("pgr: warning:")]
    if "Traceback" in text:
        return "traceback", code, text, "a traceback on stderr"
    if code == 2:
        if len(lines) == 1 and lines[0].startswith("pgr: error:"):
            return "clear error", code, text, lines[0]
        return "unclear error", code, text, repr(text[-300:])
    if code in (0, 1):
        return "ran", code, text, ""
    return "crash", code, text, f"exit code {code}"


def in_process(env: Env, n: int, timeout: float, tally: Counter, examples: dict, work: Path) -> None:
    rng = env.rng
    makers = [(scenario_case, 0.45), (cli_case, 0.35), (mission_case, 0.05)]
    if env.mrclam is not None:
        makers.append((data_case, 0.15))
    fns, weights = zip(*makers, strict=True)
    t0 = time.perf_counter()
    for i in range(n):
        case = work / f"c{i}"
        case.mkdir()
        argv, what = rng.choices(fns, weights)[0](env, case)
        kind, out = env.out_state(case)
        argv = [str(out) if a == "{out}" else a for a in argv]
        before = snapshot(out) if kind == "previous" else None
        cls, code, _, detail = run_in_process(argv, timeout)
        if cls in ("ran", "clear error") and "{out}" not in argv and str(out) in argv:
            lost = judge_folder(kind, out, before, code)
            if lost:
                cls, detail = "data lost", lost
            elif cls == "ran" and (wrong := judge_result(out, code, argv)):
                cls, detail = "wrong result", wrong
        tally[cls] += 1
        if cls in FAILURES and len(examples[cls]) < 8:
            examples[cls].append(f"{what} | --out {kind} | {detail}")
        shutil.rmtree(case, ignore_errors=True)
        if (i + 1) % 500 == 0:
            print(f"  {i + 1:,} cases, {time.perf_counter() - t0:.0f} s: {dict(tally)}", file=sys.stderr, flush=True)


# -- real processes -----------------------------------------------------------------------------------------


def processes(env: Env, m: int, tally: Counter, examples: dict, work: Path) -> None:
    rng = env.rng
    py = [sys.executable, "-m", "pgr.app.cli"]
    penv = {**os.environ, "PYTHONPATH": str(ROOT / "src")}
    for i in range(m):
        case = work / f"p{i}"
        case.mkdir()
        out = case / "out"
        shutil.copytree(env.previous, out)
        before = snapshot(out)
        doc = json.loads(json.dumps(env.scenarios[rng.choice(["fig2-4", "fig5-5", "fig5-5-switching", "car-arc"])]))
        doc["run"]["duration"] = rng.choice([5.0, 50.0, 300.0])
        doc["run"]["control_period"] = rng.choice([0.01, 0.001])
        sc = case / "s.toml"
        sc.write_text(to_toml(doc))
        argv = [*py, "run", str(sc), "--out", str(out), *rng.choice([["--no-figure"], []])]
        mode = rng.choice(["SIGTERM", "SIGTERM", "SIGINT", "race"])
        what = f"process {mode}: run {doc['name']} {doc['run']['duration']:g} s at {doc['run']['control_period']:g}"
        procs = [subprocess.Popen(argv, env=penv, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)]
        if mode == "race":
            time.sleep(rng.uniform(0.0, 1.5))
            procs.append(subprocess.Popen(argv, env=penv, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True))
        else:
            time.sleep(rng.uniform(0.0, 4.0))
            with contextlib.suppress(ProcessLookupError):
                procs[0].send_signal(signal.SIGTERM if mode == "SIGTERM" else signal.SIGINT)
        cls, detail = "ran", ""
        codes = []
        for p in procs:
            try:
                _, err = p.communicate(timeout=300)
            except subprocess.TimeoutExpired:
                p.kill()
                _, err = p.communicate()
                cls, detail = "hang", "over 300 s"
            codes.append(p.returncode)
            # died by the signal: it came while main() had no handlers set (Python was still importing
            # pgr, or main had returned), so Python's default applied; the folder is judged below
            early = p.returncode in (-signal.SIGTERM, -signal.SIGINT) or (
                p.returncode == 1 and "Fatal Python error: init_import_site" in err  # in Python's own start-up
            )
            if early:
                cls = "interrupted before start"
            elif "Traceback" in err:
                cls, detail = "traceback", err[-400:]
            elif p.returncode not in (0, 1, 2, 130, 143, -signal.SIGTERM, -signal.SIGINT):
                cls, detail = "crash", f"exit code {p.returncode}: {err[-300:]}"
            elif p.returncode == 2 and "another pgr command is writing" not in err:
                cls, detail = "unclear error", err[-300:]
        if cls in ("ran", "interrupted before start"):
            now = snapshot(out)
            ok_new = now is not None and ".pgr-output" in now and "summary.json" in now and "old-only.txt" not in now
            left = [q.name for q in case.iterdir() if q.name.startswith(".out.pgr-")]
            if left:
                cls, detail = "data lost", f"left behind: {left}"
            elif now != before and not ok_new:
                cls, detail = "data lost", "neither the old result nor a complete new one"
            elif 0 not in codes and cls == "ran":  # stopped by the signal: the old result, or the new one whole
                cls = "interrupted, result kept"
            elif mode == "race" and not (sorted(codes) == [0, 0] or sorted(codes) == [0, 2]):
                cls, detail = "crash", f"race exit codes {codes}"
        tally[cls] += 1
        if cls in FAILURES and len(examples[cls]) < 8:
            examples[cls].append(f"{what} | {detail}")
        shutil.rmtree(case, ignore_errors=True)


def main_(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--cases", type=int, default=1000, help="in-process cases")
    ap.add_argument("--processes", type=int, default=None, help="real processes (default: cases / 50, at least 20)")
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--timeout", type=float, default=60.0, help="seconds a case may take")
    ap.add_argument("--json", action="store_true", help="print the tally as one JSON object")
    a = ap.parse_args(argv)
    m = a.processes if a.processes is not None else max(20, a.cases // 50)
    rng = random.Random(a.seed)
    tally: Counter = Counter()
    proc_tally: Counter = Counter()
    examples: dict[str, list[str]] = defaultdict(list)
    t0 = time.perf_counter()
    with tempfile.TemporaryDirectory(prefix="pgr-fuzz-") as td:
        work = Path(td)
        env = Env(work, rng)
        in_process(env, a.cases, a.timeout, tally, examples, work)
        t1 = time.perf_counter()
        processes(env, m, proc_tally, examples, work)
    t2 = time.perf_counter()
    total = tally + proc_tally
    failures = sum(total[c] for c in FAILURES)
    if a.json:
        print(json.dumps({"in_process": tally, "processes": proc_tally, "failures": failures, "seed": a.seed}))
    else:
        print(f"pgr fuzz, seed {a.seed}: {a.cases:,} in-process cases in {t1 - t0:.0f} s, ", end="")
        print(f"{m} processes in {t2 - t1:.0f} s")
        classes = ["clear error", "ran", "interrupted, result kept", "interrupted before start", *FAILURES]
        print(f"{'class':<26}{'in-process':>12}{'processes':>12}")
        for c in classes:
            print(f"{c:<26}{tally[c]:>12,}{proc_tally[c]:>12,}")
        for c, ex in examples.items():
            print(f"\n{c}:")
            for e in ex:
                print(f"  {e}")
    return 1 if failures else 0


if __name__ == "__main__":
    sys.exit(main_())
