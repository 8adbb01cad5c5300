import os
import sys
import time

from pgr.estimation.datasets import load_mrclam
from pgr.estimation.runs import MRCLAMConfig, run_mrclam

DATA = os.environ.get("PGR_DATA", "../shared/data")  # the folder of mrclam/ and victoria_park/

rel = {1: (1.027, 0.986), 2: (0.999, 0.966), 3: (1.013, 0.965), 4: (0.983, 0.957), 5: (1.000, 0.998)}
robots = [int(x) for x in sys.argv[1].split(",")]
for k in robots:
    d = load_mrclam(DATA + "/mrclam/MRCLAM_Dataset6", k)
    for name, cfg in [
        ("today", MRCLAMConfig()),
        ("oracle", MRCLAMConfig(speed_scale=0.92 * rel[k][0], turn_scale=0.97 * rel[k][1])),
    ]:
        c = time.process_time()
        r = run_mrclam(d, "known", cfg=cfg, backend="isam2")
        c = time.process_time() - c
        m = r.metrics
        print(
            f"r{k} {name}: path {m['position_rmse_m']:.3f} rigid {m['position_rmse_rigid_fit_m']:.3f} rot {m['rigid_fit_rotation_deg']:+.2f} deg map {m['landmark_rmse_m']:.3f} cpu {c:.1f}",
            flush=True,
        )
