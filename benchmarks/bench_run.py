"""Responsiveness of the single-run path: ``pgr run`` end to end and ``import pgr``.

Run with ``python benchmarks/bench_run.py`` (after ``pip install -e .``). Prints a table and the
ratios against baselines measured in the same run:

* ``pgr run`` of a full 300 s scenario at a 10 ms control period (30 000 steps), in a fresh
  process (first call after install included), with and without the figure;
* the single-run simulator alone, robot-steps per second, against the same closed loop integrated
  by ``scipy.integrate.solve_ivp`` per control period (``pgr.library.simulation.reference``);
* ``import pgr`` against ``import numpy`` (the floor: pgr's core needs numpy).
"""

from __future__ import annotations

import json
import os
import platform
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

SCENARIO = """
name = "bench-300s"
[robot]
model = "car"
wheelbase = 0.256
[controller]
law = "pgr-origin"
n = 2
lambda = 0.5
lambda1 = 0.1
lambda2 = 0.1
[run]
start = [0.0, 1.0, 0.1]   # oscillates across the y-axis: runs the full 300 s
duration = 300.0
control_period = 0.01
"""


def _time_cmd(cmd: list[str], repeat: int) -> list[float]:
    out = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        subprocess.run(cmd, check=True, capture_output=True)
        out.append(time.perf_counter() - t0)
    return out


def main() -> None:
    repeat = int(os.environ.get("PGR_BENCH_REPEAT", "5"))
    tmp = Path(tempfile.mkdtemp())
    sc = tmp / "bench.toml"
    sc.write_text(SCENARIO)
    py = sys.executable
    rows = []

    run_fig = _time_cmd([py, "-m", "pgr.app.cli", "run", str(sc), "--out", str(tmp / "o")], repeat)
    run_nofig = _time_cmd([py, "-m", "pgr.app.cli", "run", str(sc), "--out", str(tmp / "o2"), "--no-figure"], repeat)
    steps = json.loads((tmp / "o" / "summary.json").read_text())["steps"]
    rows.append(("pgr run, 300 s at 10 ms, with figure (s)", statistics.median(run_fig)))
    rows.append(("pgr run, 300 s at 10 ms, no figure (s)", statistics.median(run_nofig)))

    imp_pgr = _time_cmd([py, "-c", "import pgr"], repeat)
    imp_np = _time_cmd([py, "-c", "import numpy"], repeat)
    rows.append(("import pgr (s)", statistics.median(imp_pgr)))
    rows.append(("import numpy (s), baseline", statistics.median(imp_np)))

    from pgr import Car, PGROrigin, PGROriginGains, RunSpec, simulate
    from pgr.library.simulation.reference import reference_simulate

    car = Car(0.256)
    law = PGROrigin(car, PGROriginGains(2, 0.5, 0.1, 0.1))
    sims = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        r = simulate(RunSpec(car, law.gains, duration=300.0, control_period=0.01), (0.0, 1.0, 0.1))
        sims.append(time.perf_counter() - t0)
    sim_rate = (len(r.t) - 1) / statistics.median(sims)
    t0 = time.perf_counter()
    ref_dur = 10.0
    reference_simulate(car, law, (0.0, 1.0, 0.1), duration=ref_dur, control_period=0.01)
    ref_rate = (ref_dur / 0.01) / (time.perf_counter() - t0)
    rows.append(("simulate(): robot-steps per second", sim_rate))
    rows.append(("solve_ivp closed loop: robot-steps per second, baseline", ref_rate))

    print(
        f"machine: {platform.machine()}, {os.cpu_count()} cores, Python {platform.python_version()}, "
        f"{platform.system()} {platform.release()}; median of {repeat}; {steps} steps per run"
    )
    print("| measurement | value |")
    print("|---|---|")
    for name, v in rows:
        print(f"| {name} | {v:,.3f} |" if v < 1000 else f"| {name} | {v:,.0f} |")
    print(f"| ratio simulate() / solve_ivp | {sim_rate / ref_rate:.0f}x |")
    ratio = statistics.median(imp_pgr) / statistics.median(imp_np)
    print(f"| ratio import pgr / import numpy | {ratio:.2f} |")


if __name__ == "__main__":
    main()
