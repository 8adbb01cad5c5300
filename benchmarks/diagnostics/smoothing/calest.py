import os

from pgr.estimation.datasets import load_mrclam
from pgr.estimation.runs import run_mrclam
from pgr.estimation.smoothing import SmootherConfig

DATA = os.environ.get("PGR_DATA", "../shared/data")  # the folder of mrclam/ and victoria_park/

cfg = SmootherConfig(speed_scale_std=0.05, turn_scale_std=0.05, turn_bias_std=0.01)
for k in [1, 2, 3, 4, 5]:
    r = run_mrclam(load_mrclam(DATA + "/mrclam/MRCLAM_Dataset6", k), "known", backend="isam2", smoother=cfg)
    c = r.metrics["calibration"]
    print(
        k,
        f"{r.metrics['position_rmse_m']:.3f}",
        {n: f"{v['estimate']:+.4f} +- {v['std']:.4f}" for n, v in c.items()},
        flush=True,
    )
