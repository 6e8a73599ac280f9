#!/bin/bash
# Submits every job array of stage `members` (3 member(s) in 1 group(s) of equal requests).
# Arguments go to each sbatch (e.g. --dependency=...). Submit again to resume after an interruption.
set -euo pipefail
sbatch "$@" '/work/wt-layers/target/verification/cluster_slurm/cluster/slurm/members-0.sbatch'
