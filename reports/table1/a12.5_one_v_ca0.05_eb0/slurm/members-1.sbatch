#!/bin/bash
# capsule sweep, stage `members`, group 1: 3 member(s) with equal requests; written by `capsule sweep --plan slurm`.
# Task i runs member i (/work/main/reports/table1/a12.5_one_v_ca0.05_eb0/plan.json): `capsule run` on its scene, or `capsule resume` when its folder
# holds a run in progress. Submit again after a preemption, a time-out or scancel: finished
# members exit at once, interrupted ones resume. A member that failed (failed.txt) is not run
# again until that file is removed.
# --time: 3 x the slowest member's estimated 3597 s (at least 5 min, rounded up).
# --mem: 1.5 x the largest member's estimated 502.176 MiB (rounded up to 64 MiB).
#SBATCH --job-name=capsule-members
#SBATCH --array=1,2,3
#SBATCH --ntasks=1
#SBATCH --cpus-per-task=1
#SBATCH --time=0-03:00:00
#SBATCH --mem=768M
#SBATCH --output=/work/main/reports/table1/a12.5_one_v_ca0.05_eb0/slurm/logs/members-%A_%a.out
set -u
export RAYON_NUM_THREADS="${SLURM_CPUS_PER_TASK:-1}"
CAPSULE='/work/main/target/release/capsule'
case "${SLURM_ARRAY_TASK_ID:-}" in
  1) D='/work/main/reports/table1/a12.5_one_v_ca0.05_eb0/runs/V-1.0_eta-0.0-0cb353f6' ;; # V=1.0 eta=0.0
  2) D='/work/main/reports/table1/a12.5_one_v_ca0.05_eb0/runs/V-1.0_eta-5.0-3fa8eb72' ;; # V=1.0 eta=5.0
  3) D='/work/main/reports/table1/a12.5_one_v_ca0.05_eb0/runs/V-1.0_eta-10.0-bb7ce51e' ;; # V=1.0 eta=10.0
  *) echo "array task ${SLURM_ARRAY_TASK_ID:-unset} is no member of this script" >&2; exit 2 ;;
esac
if [ -e "$D/summary.json" ]; then echo "$D: finished already"; exit 0; fi
if [ -e "$D/failed.txt" ]; then echo "$D: failed earlier (remove $D/failed.txt to run it again):" >&2; cat "$D/failed.txt" >&2; exit 1; fi
if [ -e "$D/checkpoint.bin" ] || [ -e "$D/timeseries.csv" ]; then
  set -- resume --quiet "$D"
else
  set -- run --quiet "$D/scene.toml" --out "$D"
fi
E="/work/main/reports/table1/a12.5_one_v_ca0.05_eb0/slurm/logs/members-task$SLURM_ARRAY_TASK_ID.stderr"
echo "$(date -u +%FT%TZ) capsule $*"
"$CAPSULE" "$@" 2>"$E"
rc=$?
cat "$E" >&2
# Exit 1 is capsule's own error (bad input, unstable run, no room): the member failed, and its
# error goes to its folder for `capsule collect`. A signal (scancel, time-out) is no failure: the
# next submission resumes. A folder in use by another task is not this member's failure either.
if [ "$rc" = 1 ] && ! grep -q "in use by another capsule process" "$E"; then
  sed -n 's/^error: //p' "$E" >"$D/.failed.txt.tmp-$$" && mv "$D/.failed.txt.tmp-$$" "$D/failed.txt"
fi
exit "$rc"
