#!/bin/bash
cd /work/main
date -u +"start %H:%M:%S"
bash ../shared/tools/perf/run-stream.sh 2048 5 > /tmp/perf21/stream1.log 2>&1
date -u +"criterion %H:%M:%S"
cargo bench -p capsule-lbm-benches --bench lbm_step > /tmp/perf21/criterion.log 2>&1
date -u +"lbmpy %H:%M:%S"
bash ../shared/tools/perf/bench-lbmpy.sh full > /tmp/perf21/lbmpy.log 2>&1
date -u +"stream2 %H:%M:%S"
bash ../shared/tools/perf/run-stream.sh 2048 5 > /tmp/perf21/stream2.log 2>&1
date -u +"end %H:%M:%S"
