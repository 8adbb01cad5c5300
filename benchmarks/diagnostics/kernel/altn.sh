#!/bin/bash
# usage: altn.sh ROUNDS SRC... : pgr bench --json of the checkouts SRC... (their src folders) alternated, ROUNDS
# times, one line a run
R=$1; shift
for r in $(seq 1 $R); do
  for PP in "$@"; do
    out=$(PYTHONPATH=$PP python -m pgr bench --json 2>&1)
    echo "$r $PP load=$(cut -d' ' -f1 /proc/loadavg) $(echo "$out" | python -c 'import json,sys; d=json.loads(sys.stdin.read()); print("ratio_cpu=%.3f engine_cpu=%.1fM limit_cpu=%.1fM engine=%.1fM limit=%.1fM ratio_wall=%.3f" % (d["ratio_engine_limit_cpu"], d["engine_per_cpu_second"]/1e6, d["limit_per_cpu_second"]/1e6, d["engine"]/1e6, d["limit"]/1e6, d["ratio_engine_limit"]))')"
  done
done
