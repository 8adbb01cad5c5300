"""The EKF-SLAM filter against a baseline checkout, in the same run: the whole Victoria Park run and the
cost of one scan's update against the number of landmarks.

    python benchmarks/bench_filter.py --baseline BASE_SRC [--runs 3] [--data DIR] [--sizes 50,100,200,400,800]
                                      [--skip-victoria-park] [--json FILE]

``BASE_SRC`` is the ``src`` folder of another checkout of pgr 0.3 or later, whose modules are where this
script imports them (e.g. ``git archive REV src | tar -x -C /tmp/base``, then ``--baseline
/tmp/base/src``). Each measurement runs in a fresh process
(``PYTHONPATH`` set to the code measured), baseline and current code alternately, ``--runs`` times:

* **Victoria Park**: ``run_victoria_park`` over the whole run (the filter, as ``pgr slam victoria-park``
  times it in ``summary.json``'s ``seconds``), its wall and CPU time and the path RMS (which must agree);
* **per scan against N**: a filter with N point landmarks on a ring around the vehicle (random, fixed
  seed, correlated through the pose), then the time of one ``update`` with 5 features of known
  landmarks (known association, each reading gated: the association search itself depends on how
  the landmarks stand, not on N) and of one prediction, the median of 40.

The machine is shared: read the times of one run against each other (the ratio), not against another day.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import statistics
import subprocess
import sys
import time
from pathlib import Path

_VP = r"""
import json, sys, time
from pgr.library.datasets.loaders import load_victoria_park
from pgr.studies.dataset_runs import run_victoria_park
d = load_victoria_park(sys.argv[1])
c = time.process_time()
r = run_victoria_park(d)
print(json.dumps({"seconds": r.seconds, "cpu": time.process_time() - c,
                  "rmse": r.metrics["position_rmse_m"], "landmarks": int(r.landmarks.shape[0])}))
"""

_SCAN = r"""
import json, math, sys, time
import numpy as np
from threadpoolctl import threadpool_limits
import scipy.linalg.blas  # noqa: F401
from pgr.library.estimation.ekf_slam import EKFSlam
from pgr.library.estimation.measurement import predict_measurement
from pgr.library.estimation.motion import victoria_park_motion

out = {}
with threadpool_limits(limits=1, user_api="blas"):
    for n in [int(v) for v in sys.argv[1].split(",")]:
        rng = np.random.default_rng(7)
        ekf = EKFSlam((0.0, 0.0, 0.0), np.diag([0.01, 0.01, 0.001]))
        R = np.diag([0.5**2, math.radians(2.0) ** 2])
        ang = np.linspace(-math.pi, math.pi, n, endpoint=False)
        rad = 5.0 + 25.0 * rng.random(n)
        for j in range(n):  # one landmark a scan, each after a short drive: all correlated through the pose
            z = np.array([[rad[j], ang[j]]])
            ekf.update(z, R, labels=[j])
            new, G, V = victoria_park_motion(ekf.pose, 0.01, 0.0, 0.01)
            ekf.predict(new, G, V, np.diag([0.25, 0.003]), np.diag([2.5e-5, 2.5e-5, 7.6e-7]))
        lm = ekf.landmarks().copy()
        near = np.argsort(np.hypot(lm[:, 0], lm[:, 1]))[:5]
        ups, preds = [], []
        for _ in range(40):
            e = EKFSlam.__new__(EKFSlam)
            e.__dict__.update({k: (v.copy() if isinstance(v, np.ndarray) else v) for k, v in ekf.__dict__.items()})
            e.counts = dict(ekf.counts)
            z = predict_measurement(e.pose, lm[near], False)[0] + rng.normal(scale=[0.1, 0.005], size=(5, 2))
            new, G, V = victoria_park_motion(e.pose, 1.0, 0.05, 0.025)
            c = time.perf_counter()
            e.predict(new, G, V, np.diag([0.25, 0.003]), np.diag([2.5e-5, 2.5e-5, 7.6e-7]))
            preds.append(time.perf_counter() - c)
            c = time.perf_counter()
            e.update(z, R, labels=[int(j) for j in near], t=1.0)
            ups.append(time.perf_counter() - c)
        out[n] = {"update_s": float(np.median(ups)), "predict_s": float(np.median(preds))}
print(json.dumps(out))
"""


def _run(src: str, code: str, *args: str) -> dict:
    env = dict(os.environ, PYTHONPATH=src)
    p = subprocess.run([sys.executable, "-c", code, *args], env=env, capture_output=True, text=True, check=False)
    if p.returncode != 0:
        raise SystemExit(
            f"measurement failed ({src}): {p.stderr.strip().splitlines()[-1] if p.stderr else p.returncode}"
        )
    return json.loads(p.stdout.strip().splitlines()[-1])


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--baseline", required=True, metavar="BASE_SRC", help="the src folder of the baseline checkout")
    ap.add_argument("--current", default=None, metavar="SRC", help="the src folder measured (default: this checkout's)")
    ap.add_argument("--runs", type=int, default=3)
    ap.add_argument("--data", default=None, help="folder with victoria_park/ (default: ../shared/data)")
    ap.add_argument("--sizes", default="50,100,200,400,800")
    ap.add_argument("--skip-victoria-park", action="store_true")
    ap.add_argument("--json", default=None, metavar="FILE")
    args = ap.parse_args(argv)
    own = args.current or str(Path(__file__).resolve().parents[1] / "src")
    codes = {"baseline": args.baseline, "current": own}
    res: dict = {"vp": {k: [] for k in codes}, "scan": {k: [] for k in codes}}
    vp = None
    if not args.skip_victoria_park:
        sys.path.insert(0, own)
        from pgr.library.datasets.loaders import find_data_dir

        data = find_data_dir(args.data)
        vp = data / "victoria_park" if data is not None else None
    for r in range(args.runs):
        for name, src in codes.items():
            if vp is not None:
                v = _run(src, _VP, str(vp))
                res["vp"][name].append(v)
                print(
                    f"run {r + 1} {name}: Victoria Park {v['seconds']:.2f} s (cpu {v['cpu']:.2f} s), "
                    f"path RMS {v['rmse']:.6f} m",
                    file=sys.stderr,
                    flush=True,
                )
            res["scan"][name].append(_run(src, _SCAN, args.sizes))
    res["info"] = {
        "machine": platform.platform(),
        "processor": platform.processor(),
        "cpus": os.cpu_count(),
        "python": platform.python_version(),
        "load_average": os.getloadavg(),
        "date": time.strftime("%Y-%m-%d %H:%M"),
    }
    if vp is not None:
        print("| run | baseline s (cpu) | current s (cpu) | ratio wall | ratio cpu | path RMS baseline / current |")
        print("|---|---|---|---|---|---|")
        for i, (b, c) in enumerate(zip(res["vp"]["baseline"], res["vp"]["current"], strict=True)):
            print(
                f"| {i + 1} | {b['seconds']:.2f} ({b['cpu']:.2f}) | {c['seconds']:.2f} ({c['cpu']:.2f}) "
                f"| {b['seconds'] / c['seconds']:.2f} | {b['cpu'] / c['cpu']:.2f} "
                f"| {b['rmse']:.6f} / {c['rmse']:.6f} m |"
            )
    sizes = [int(v) for v in args.sizes.split(",")]

    def spread(n: int, name: str, key: str, scale: float) -> str:
        v = [run[str(n)][key] * scale for run in res["scan"][name]]
        return f"{statistics.median(v):.3g} ({min(v):.3g}-{max(v):.3g})"

    print()
    print("| N | update baseline (ms) | update current (ms) | ratio | predict baseline (us) | predict current (us) |")
    print("|---|---|---|---|---|---|")
    for n in sizes:
        rb = statistics.median(run[str(n)]["update_s"] for run in res["scan"]["baseline"])
        rc = statistics.median(run[str(n)]["update_s"] for run in res["scan"]["current"])
        upd = f"{spread(n, 'baseline', 'update_s', 1e3)} | {spread(n, 'current', 'update_s', 1e3)}"
        pre = f"{spread(n, 'baseline', 'predict_s', 1e6)} | {spread(n, 'current', 'predict_s', 1e6)}"
        print(f"| {n} | {upd} | {rb / rc:.2f} | {pre} |")
    if args.json:
        Path(args.json).write_text(json.dumps(res, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
