#!/bin/bash
cd /work/main
H=../shared/tools/perf
export XDG_CONFIG_HOME=/tmp/lbmpy-xdg/config XDG_CACHE_HOME=/tmp/lbmpy-xdg/cache OMP_PROC_BIND=close OMP_PLACES=cores
for r in 1 2; do
  date -u +"round $r criterion %H:%M:%S"
  cargo bench -p capsule-lbm-benches --bench lbm_step -- '^lbm_step_125x125x100/mrt_force/(f64|f32_math)_in_place/1t$' 2>&1 | grep -E "^lbm_step|thrpt" 
  date -u +"round $r lbmpy %H:%M:%S"
  for dt in float32 float64; do
    OMP_NUM_THREADS=1 /tmp/lbmpy-venv/bin/python $H/bench_lbmpy.py --size 125 125 100 --steps 20 --repeats 5 --method mrt --force field --dtype $dt --isa avx 2>&1 | grep RESULT
  done
done
date -u +"end %H:%M:%S"
