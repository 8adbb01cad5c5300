import os
import sys
import time

from pgr.estimation.datasets import load_victoria_park
from pgr.estimation.runs import run_victoria_park
from pgr.estimation.smoothing import SmootherConfig

DATA = os.environ.get("PGR_DATA", "../shared/data")  # the folder of mrclam/ and victoria_park/

d = load_victoria_park(DATA + "/victoria_park")
for spec in sys.argv[1:]:
    kw = dict(update_every=20)
    for item in spec.split(","):
        if item and item not in ("default", "ekf"):
            k, v = item.split("=")
            kw[k] = float(v) if "." in v or "e" in v else int(v)
    if spec.startswith("ekf"):
        c = time.process_time()
        r = run_victoria_park(d, backend="ekf")
        c = time.process_time() - c
    else:
        c = time.process_time()
        r = run_victoria_park(d, backend="isam2", smoother=SmootherConfig(**kw))
        c = time.process_time() - c
    print(
        f"VP {spec}: {r.metrics['position_rmse_m']:.3f} m online {r.metrics.get('position_rmse_online_m', float('nan')):.3f} wall {r.seconds:.1f} cpu {c:.1f} cal {r.metrics.get('calibration')}",
        flush=True,
    )
