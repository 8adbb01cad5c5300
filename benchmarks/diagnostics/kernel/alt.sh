for r in 9 10 11; do
  for side in old new; do
    if [ $side = old ]; then PP=${OLD_SRC:?set OLD_SRC to the old checkout's src}; else PP=${NEW_SRC:-src}; fi
    out=$(PYTHONPATH=$PP python -m pgr bench --json 2>&1)
    echo "$r $side load=$(cut -d' ' -f1 /proc/loadavg) $(echo "$out" | python -c 'import json,sys; d=json.loads(sys.stdin.read()); print("ratio_cpu=%.3f engine_cpu=%.1fM limit_cpu=%.1fM engine=%.1fM limit=%.1fM ratio_wall=%.3f" % (d["ratio_engine_limit_cpu"], d["engine_per_cpu_second"]/1e6, d["limit_per_cpu_second"]/1e6, d["engine"]/1e6, d["limit"]/1e6, d["ratio_engine_limit"]))')"
  done
done
