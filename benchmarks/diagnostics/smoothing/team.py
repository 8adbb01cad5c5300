import json
import os
import sys
import time

from pgr.estimation.datasets import load_mrclam
from pgr.estimation.runs import run_mrclam, run_mrclam_team

D = os.environ.get("PGR_DATA", "../shared/data") + "/mrclam/MRCLAM_Dataset6"
robots = [int(a) for a in sys.argv[2].split(",")]
data = [load_mrclam(D, k) for k in robots]
print("t0", [d.t0 for d in data], flush=True)
out = {}
if len(sys.argv) > 3:  # single runs too (new code), alternated with the team run
    for d in data:
        c0 = time.process_time()
        r = run_mrclam(d, "known", backend="isam2")
        out[f"single{d.robot}"] = dict(
            cpu=time.process_time() - c0,
            **{
                m: r.metrics[m]
                for m in (
                    "position_rmse_m",
                    "position_rmse_online_m",
                    "position_rmse_rigid_fit_m",
                    "landmark_rmse_m",
                    "heading_rmse_rad",
                )
            },
        )
        print(d.robot, out[f"single{d.robot}"], flush=True)
tr = run_mrclam_team(data)
out["team"] = tr.metrics
out["team_counts"] = [r.counts for r in tr.runs]
print(json.dumps(tr.metrics, indent=1), flush=True)
json.dump(out, open(sys.argv[1], "w"), indent=1)
