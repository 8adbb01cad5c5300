"""EKF against iSAM2 against dead reckoning on the real datasets: path RMS, landmark RMS, time.

    python benchmarks/bench_smoothing.py [--data DIR] [--robots 1,2,3,4,5] [--skip-victoria-park]
                                         [--runs slam/unknown,...] [--backends ekf,isam2]
                                         [--json FILE] [--markdown FILE]

Runs, with the settings ``pgr slam`` uses (``pgr.studies.dataset_runs``):

* MRCLAM Dataset 6 (or every ``MRCLAM_Dataset*`` folder found), each robot: SLAM with known
  association, SLAM with unknown association and localisation on the surveyed map (known
  association), each with ``--backend ekf`` and ``--backend isam2``;
* Victoria Park, the whole run, with both back ends.

For every run it records the path RMS error (MRCLAM: against Vicon, no fit; Victoria Park: against
GPS after the rigid fit, as ``pgr slam`` reports it), the landmark RMS error (MRCLAM), the error left
after a rigid fit of the path (MRCLAM, ``position_rmse_rigid_fit_m``), dead reckoning, the wall
time and the process (CPU) time of the estimator, and prints a Markdown table. The machine is shared:
the CPU time and the EKF measured in the same run are the baseline to read the wall times against.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import platform
import sys
import time
from pathlib import Path

from pgr.library.datasets.loaders import find_data_dir, load_mrclam, load_victoria_park, mrclam_robots
from pgr.studies.dataset_runs import run_mrclam, run_victoria_park

RUNS = (("slam", "known"), ("slam", "unknown"), ("localize", "known"))
BACKENDS = ("ekf", "isam2")


def _row(dataset: str, robot, mode: str, assoc: str, backend: str, run, cpu: float) -> dict:
    m = run.metrics
    return {
        "dataset": dataset,
        "robot": robot,
        "mode": mode,
        "association": assoc,
        "backend": backend,
        "position_rmse_m": m["position_rmse_m"],
        "position_rmse_online_m": m.get("position_rmse_online_m", math.nan),
        "position_rmse_rigid_fit_m": m.get("position_rmse_rigid_fit_m", math.nan),
        "landmark_rmse_m": m.get("landmark_rmse_m", math.nan),
        "landmarks": int(run.landmarks.shape[0]),
        "dead_reckoning_rmse_m": m["dead_reckoning_rmse_m"],
        "seconds": run.seconds,
        "cpu_seconds": cpu,
    }


def _timed(fn):
    c0 = time.process_time()
    run = fn()
    return run, time.process_time() - c0


def _f(v: float, nd: int = 3) -> str:
    return "-" if v is None or (isinstance(v, float) and math.isnan(v)) else f"{v:.{nd}f}"


def markdown(rows: list[dict]) -> str:
    """One line per dataset, robot and run: EKF and iSAM2 side by side, dead reckoning beside."""
    out = [
        "| dataset | robot | run | DR path | EKF path | iSAM2 path | iSAM2 online | EKF map | iSAM2 map "
        "| EKF s (cpu) | iSAM2 s (cpu) |",
        "|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    keys = []
    for r in rows:
        k = (r["dataset"], r["robot"], r["mode"], r["association"])
        if k not in keys:
            keys.append(k)
    means: dict = {}
    for k in keys:
        by = {r["backend"]: r for r in rows if (r["dataset"], r["robot"], r["mode"], r["association"]) == k}
        e, i = by.get("ekf"), by.get("isam2")
        ref = e or i
        run = f"{k[2]}, {k[3]}" if k[2] == "slam" else f"{k[2]} ({k[3]})"
        cells = [
            k[0],
            str(k[1] if k[1] is not None else "-"),
            run,
            _f(ref["dead_reckoning_rmse_m"]),
            _f(e["position_rmse_m"]) if e else "-",
            _f(i["position_rmse_m"]) if i else "-",
            _f(i["position_rmse_online_m"]) if i else "-",
            _f(e["landmark_rmse_m"]) if e and k[2] == "slam" else "-",
            _f(i["landmark_rmse_m"]) if i and k[2] == "slam" else "-",
            f"{e['seconds']:.1f} ({e['cpu_seconds']:.1f})" if e else "-",
            f"{i['seconds']:.1f} ({i['cpu_seconds']:.1f})" if i else "-",
        ]
        out.append("| " + " | ".join(cells) + " |")
        if k[1] is not None:
            for b, r in by.items():
                means.setdefault((k[0], k[2], k[3], b), []).append(r)
    if means:
        out.append("")
        out.append(
            "| dataset | run | back end | mean path RMS (m) | mean landmark RMS (m) | mean rigid-fit residual (m) |"
        )
        out.append("|---|---|---|---|---|---|")
        for (ds, mode, assoc, b), rs in means.items():
            n = len(rs)
            lm = [r["landmark_rmse_m"] for r in rs if not math.isnan(r["landmark_rmse_m"])]
            out.append(
                f"| {ds} | {mode}, {assoc} | {b} | {_f(sum(r['position_rmse_m'] for r in rs) / n)} "
                f"| {_f(sum(lm) / len(lm)) if lm and mode == 'slam' else '-'} "
                f"| {_f(sum(r['position_rmse_rigid_fit_m'] for r in rs) / n)} |"
            )
    return "\n".join(out)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--data", default=None, help="folder with mrclam/ and victoria_park/ (default: ../shared/data)")
    ap.add_argument("--robots", default=None, help="MRCLAM robots, e.g. 1,2,3 (default: all)")
    ap.add_argument("--skip-victoria-park", action="store_true")
    ap.add_argument("--skip-mrclam", action="store_true")
    ap.add_argument(
        "--runs",
        default=None,
        help="MRCLAM runs, mode/association, e.g. slam/unknown (default: "
        + ",".join(f"{m}/{a}" for m, a in RUNS)
        + ")",
    )
    ap.add_argument("--backends", default=None, help="back ends, e.g. ekf (default: " + ",".join(BACKENDS) + ")")
    ap.add_argument("--json", default=None, metavar="FILE")
    ap.add_argument("--markdown", default=None, metavar="FILE")
    args = ap.parse_args(argv)
    runs = RUNS
    if args.runs:
        runs = tuple(tuple(r.split("/", 1)) for r in args.runs.split(","))
        bad = [f"{m}/{a}" for m, a in runs if (m, a) not in RUNS]
        if bad:
            ap.error(f"--runs: {', '.join(bad)} (allowed: {', '.join(f'{m}/{a}' for m, a in RUNS)})")
    backends = BACKENDS
    if args.backends:
        backends = tuple(args.backends.split(","))
        bad = [b for b in backends if b not in BACKENDS]
        if bad:
            ap.error(f"--backends: {', '.join(bad)} (allowed: {', '.join(BACKENDS)})")
    data = find_data_dir(args.data)
    if data is None:
        print("no data folder (pass --data DIR with mrclam/ and victoria_park/)", file=sys.stderr)
        return 2
    rows: list[dict] = []
    if not args.skip_mrclam:
        for ds in sorted((data / "mrclam").glob("MRCLAM_Dataset*")):
            robots = mrclam_robots(ds)
            if args.robots:
                robots = [r for r in robots if str(r) in args.robots.split(",")]
            for k in robots:
                d = load_mrclam(ds, k)
                for mode, assoc in runs:
                    for b in backends:
                        run, cpu = _timed(lambda d=d, a=assoc, b=b, m=mode: run_mrclam(d, a, backend=b, mode=m))
                        rows.append(_row(ds.name, k, mode, assoc, b, run, cpu))
                        r = rows[-1]
                        print(
                            f"{ds.name} robot {k} {mode}/{assoc} {b}: path {r['position_rmse_m']:.3f} m, "
                            f"map {r['landmark_rmse_m']:.3f} m, {r['seconds']:.1f} s (cpu {cpu:.1f} s)",
                            file=sys.stderr,
                            flush=True,
                        )
    vp = data / "victoria_park"
    if not args.skip_victoria_park and (vp / "aa3_dr.mat").is_file():
        d = load_victoria_park(vp)
        for b in backends:
            run, cpu = _timed(lambda b=b: run_victoria_park(d, backend=b))
            rows.append(_row("victoria-park", None, "slam", "unknown", b, run, cpu))
            print(f"victoria-park {b}: {rows[-1]['position_rmse_m']:.3f} m, {run.seconds:.1f} s", file=sys.stderr)
    table = markdown(rows)
    print(table)
    info = {
        "machine": platform.platform(),
        "python": platform.python_version(),
        "cpus": os.cpu_count(),
        "load_average": os.getloadavg(),
        "date": time.strftime("%Y-%m-%d"),
    }
    if args.json:
        Path(args.json).write_text(json.dumps({"info": info, "rows": rows}, indent=1))
    if args.markdown:
        Path(args.markdown).write_text(table + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
