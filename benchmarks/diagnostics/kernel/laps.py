"""The driver's CPU between chunks, part by part, on pgr bench's engine workload.

A copy of pgr.batch.engine._drive_lanes (the worker's loop) with a thread_time() lap after each part (the copy is made from the
installed source; an assertion fails if the source no longer has the lines the laps go after) runs in
place of the driver. usage: laps.py [STARTS]; TH= sets the workers (default 2)."""

import inspect
import math
import os
import sys
import time
from collections import defaultdict

import numpy as np

import pgr.batch.engine as E
from pgr.hybrid.switching import SwitchingConfig
from pgr.laws.pgr_origin import PGROriginGains
from pgr.models import Car

T = defaultdict(float)
LAP = "_t = time.thread_time(); T[{!r}] += _t - _l; _l = _t\n"
src = inspect.getsource(E._drive_lanes)
laps = [  # (a line of _drive_lanes, the lap put before it, with its indentation)
    ("        st = np.flatnonzero(s.status == _STOPPED)", "        _l = time.thread_time()\n"),
    ("        if len(st):\n            rid", "        " + LAP.format("scan")),
    ("        if len(st) and complete:\n", "        " + LAP.format("stops")),
    ("        if playing is not None:\n", "        " + LAP.format("switch")),
    ("        status = s.status\n", "        " + LAP.format("manoeuvres")),
    ("        if not c.queue.empty():", "        " + LAP.format("write back")),
    ("        if s.reserve:\n            s.lanes_from_reserve()", "        " + LAP.format("take")),
    ("        live = (s.status == 0.0)", "        " + LAP.format("reserve")),
    ("        # compacting costs a copy", "        " + LAP.format("end")),
    ("    return {\n", "        " + LAP.format("compact")),
]
for line, lap in laps:
    assert src.count(line) == 1, line
    src = src.replace(line, lap + line)
ns = dict(vars(E))
ns["T"] = T
exec(compile(src, "laps(_drive_lanes)", "exec"), ns)
E._drive_lanes = ns["_drive_lanes"]

starts = int(sys.argv[1]) if len(sys.argv) > 1 else 200_000
car = Car(0.256, math.pi / 6)
g = PGROriginGains(2, 0.5, 0.1, 0.1)
rng = np.random.default_rng(0)
S = np.column_stack([rng.uniform(-5, 5, starts), rng.uniform(-5, 5, starts), rng.uniform(-math.pi, math.pi, starts)])
E.simulate_batch(car, g, S[:64], duration=0.1, control_period=0.01)
T.clear()
prof = {}
c0 = time.process_time()
b = E.simulate_batch(
    car,
    g,
    S,
    duration=20.0,
    control_period=0.01,
    switching=SwitchingConfig("lambda2", 0.02),
    threads=int(os.environ.get("TH", 2)),
    profile=prof,
)
cpu = time.process_time() - c0
# the kernel's CPU on every thread; the driver's is its worker's thread outside the kernel; the workers' CPU adds the
# kernel's other threads while a worker ran alone (they are not in its thread's cpu_seconds)
kc = sum(w["kernel_team_cpu_seconds"] for w in prof["workers"])
driver = sum(w["cpu_seconds"] - w["kernel_cpu_seconds"] for w in prof["workers"])
wc = kc + driver
print(f"{b.steps / 1e6:.1f} M robot-steps, process CPU {cpu:.2f} s: {b.steps / cpu / 1e6:.2f} M / CPU s")
print(f"kernel {kc:.2f} s, workers {wc:.2f} s, driver {driver:.2f} s, the rest of the process {cpu - wc:.2f} s")
for k, v in sorted(T.items(), key=lambda kv: -kv[1]):
    print(f"  {k:12s} {v:.3f} s")
