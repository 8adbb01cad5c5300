"""EKF-SLAM benchmark: time per filter step against the number of landmarks, O(N^2) against dense.

    python benchmarks/bench_slam.py [--json] [--data DIR]

For N = 10 ... 500 landmarks (no signature, state 3 + 2N) it times, in the same run and on the same
filter state: one prediction (O(N) pose rows against the dense G Sigma G^T of (6-16)), one update
with one feature and one joint update with five features (the Joseph form as a rank-2km correction
against the dense (I - K H) Sigma (I - K H)^T + K Q K^T with full-size H). It prints medians and
the dense / pgr ratio. With the Victoria Park folder (``--data``, default ../shared/data) it also
times the whole Victoria Park run.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import statistics
import time
from pathlib import Path

import numpy as np

from pgr.library.estimation import EKFSlam, MeasurementNoise
from pgr.library.estimation.measurement import predict_measurement
from pgr.library.estimation.motion import car_motion
from pgr.library.estimation.reference import dense_predict, dense_update


def make_filter(n: int, seed: int = 0) -> EKFSlam:
    rng = np.random.default_rng(seed)
    ekf = EKFSlam((0.0, 0.0, 0.0), np.diag([0.01, 0.01, 0.001]))
    R = MeasurementNoise(0.05, 0.01).matrix(False)
    # build the correlated state of a real run: landmarks enter from a moving, uncertain pose
    for j in range(n):
        z = np.array([[rng.uniform(2, 30), rng.uniform(-1.5, 1.5)]])
        ekf.update(z, R, labels=[j])
        new, G, V = car_motion(ekf.pose, 2.0, rng.uniform(-0.3, 0.3), 0.1, 2.83, 3.78)
        ekf.predict(new, G, V, np.diag([0.25, 0.003]))
    return ekf


def _median_time(repeats: int, fn, *args) -> float:
    fn(*args)  # warm-up (BLAS threads, caches)
    ts = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn(*args)
        ts.append(time.perf_counter() - t0)
    return statistics.median(ts)


def _ours(ekf, pairs, z, Rk) -> None:
    # repeated on the running state: the cost does not depend on the values
    ekf._joint_update(pairs, z, Rk)


def bench(sizes=(10, 20, 50, 100, 200, 500), repeats: int = 21) -> list[dict]:
    rows = []
    R1 = MeasurementNoise(0.05, 0.01).matrix(False)
    for n in sizes:
        ekf = make_filter(n)
        x0, P0 = ekf.mean.copy(), ekf.cov.copy()
        rng = np.random.default_rng(n)
        row = {"landmarks": n, "state": int(x0.size)}
        for k in (1, 5):
            js = list(rng.choice(n, size=min(k, n), replace=False))
            z = predict_measurement(ekf.pose, ekf.landmarks()[js], False)[0] + 0.01
            Rk = np.broadcast_to(R1, (len(js), 2, 2)).copy()
            pairs = list(enumerate(int(j) for j in js))
            ekf._x, ekf._P = x0.copy(), P0.copy()
            row[f"update{k}_ms"] = _median_time(repeats, _ours, ekf, pairs, z, Rk) * 1e3
            dense_t = _median_time(5, dense_update, x0, P0, pairs, z, Rk, False)
            row[f"dense_update{k}_ms"] = dense_t * 1e3
            row[f"ratio_update{k}"] = row[f"dense_update{k}_ms"] / row[f"update{k}_ms"]
        new, G, V = car_motion(ekf.pose, 2.0, 0.1, 0.025, 2.83, 3.78)
        M = np.diag([0.25, 0.003])
        ekf._x, ekf._P = x0.copy(), P0.copy()
        row["predict_ms"] = _median_time(repeats * 5, ekf.predict, new, G, V, M) * 1e3
        row["dense_predict_ms"] = _median_time(5, dense_predict, x0, P0, new, G, V, M) * 1e3
        row["ratio_predict"] = row["dense_predict_ms"] / row["predict_ms"]
        rows.append(row)
    return rows


def victoria_park_seconds(data: Path) -> dict | None:
    vp = data / "victoria_park"
    if not (vp / "aa3_dr.mat").is_file():
        return None
    from pgr.library.datasets.loaders import load_victoria_park
    from pgr.studies.dataset_runs import run_victoria_park

    t0 = time.perf_counter()
    d = load_victoria_park(vp)
    load = time.perf_counter() - t0
    r = run_victoria_park(d)
    return {
        "load_s": load,
        "filter_s": r.seconds,
        "steps": r.counts["predictions"],
        "landmarks": int(r.landmarks.shape[0]),
        "position_rmse_m": r.metrics["position_rmse_m"],
    }


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--json", action="store_true")
    ap.add_argument("--data", default=str(Path(__file__).resolve().parents[2] / "shared" / "data"))
    ap.add_argument("--no-victoria-park", action="store_true")
    args = ap.parse_args()
    rows = bench()
    vp = None if args.no_victoria_park else victoria_park_seconds(Path(args.data))
    machine = (
        f"{platform.processor() or platform.machine()}, {os.cpu_count()} cores, Python {platform.python_version()}"
    )
    if args.json:
        print(json.dumps({"machine": machine, "rows": rows, "victoria_park": vp}))
        return
    print(f"machine: {machine}")
    print(
        f"{'N':>5} {'state':>6} | {'predict':>9} {'dense':>9} {'x':>6} | {'1 feature':>9} {'dense':>9} {'x':>6} | "
        f"{'5 features':>10} {'dense':>9} {'x':>6}   (ms)"
    )
    for r in rows:
        print(
            f"{r['landmarks']:>5} {r['state']:>6} | {r['predict_ms']:9.4f} {r['dense_predict_ms']:9.3f} "
            f"{r['ratio_predict']:6.0f} | {r['update1_ms']:9.4f} {r['dense_update1_ms']:9.3f} "
            f"{r['ratio_update1']:6.0f} | "
            f"{r['update5_ms']:10.4f} {r['dense_update5_ms']:9.3f} {r['ratio_update5']:6.0f}"
        )
    if vp:
        print(
            f"Victoria Park, whole run: {vp['steps']} steps, {vp['landmarks']} landmarks, "
            f"filter {vp['filter_s']:.1f} s "
            f"(+ {vp['load_s']:.1f} s loading), RMS error against GPS {vp['position_rmse_m']:.2f} m"
        )


if __name__ == "__main__":
    main()
