import math
import os
import sys
import time
from dataclasses import replace

from pgr.estimation.datasets import load_victoria_park
from pgr.estimation.runs import run_victoria_park

DATA = os.environ.get("PGR_DATA", "../shared/data")  # the folder of mrclam/ and victoria_park/

d0 = load_victoria_park(DATA + "/victoria_park")
for spec in sys.argv[1:]:
    be, s, b = spec.split(":")
    s = float(s)
    b = math.radians(float(b))
    d = replace(d0, speed=d0.speed * s, steering=d0.steering + b)
    c = time.process_time()
    r = run_victoria_park(d, backend=be)
    c = time.process_time() - c
    print(
        f"VP {be} speed x{s} steer {math.degrees(b):+.2f} deg: {r.metrics['position_rmse_m']:.3f} m, wall {r.seconds:.1f} cpu {c:.1f}",
        flush=True,
    )
