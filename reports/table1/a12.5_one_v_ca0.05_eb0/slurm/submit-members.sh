#!/bin/bash
# Submits every job array of stage `members` (5 member(s) in 2 group(s) of equal requests).
# Arguments go to each sbatch (e.g. --dependency=...). Submit again to resume after an interruption.
set -euo pipefail
sbatch "$@" '/work/main/reports/table1/a12.5_one_v_ca0.05_eb0/slurm/members-0.sbatch'
sbatch "$@" '/work/main/reports/table1/a12.5_one_v_ca0.05_eb0/slurm/members-1.sbatch'
