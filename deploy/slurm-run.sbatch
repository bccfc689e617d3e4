#!/usr/bin/env bash
# Runs one scenario on a cluster node without a server:
#   sbatch deploy/slurm-run.sbatch cases/dambreak.json out/dambreak.h5
#SBATCH --job-name=slidewave
#SBATCH --nodes=1
#SBATCH --ntasks=1
#SBATCH --cpus-per-task=2
#SBATCH --signal=TERM@60
set -euo pipefail
case_file=${1:?usage: sbatch slurm-run.sbatch CASE.json OUT.h5}
out=${2:?usage: sbatch slurm-run.sbatch CASE.json OUT.h5}
# A requeued job continues from its checkpoint (if the result file holds one).
exec slidewave-run "$case_file" --out "$out" --threads "${SLURM_CPUS_PER_TASK:-1}" --resume-if-any
