#!/bin/bash
# A design study on a Slurm cluster: one MPI rank per node, one worker thread per core.
#
#   sbatch studies/slurm/study.sbatch [STUDY.yaml] [OUT_DIR]
#
# defaults: studies/geometry_search.yaml into reports/geometry_search/. Rank 0 writes every
# file (the output directory must be on a shared file system only for rank 0's node, but the
# study file, plant and mechanism files must be readable on every node). Every evaluation is
# appended and flushed as it finishes, and the job always passes --resume (a missing or empty
# directory starts a fresh study), so a job that hits its time limit or is preempted continues
# where it stopped when it is submitted again (or requeued): `sbatch --requeue` is safe.
# The results are identical to one process's (tasks are spread by id; records keyed by
# (task, index)).
#SBATCH --job-name=primer-study
#SBATCH --nodes=4
#SBATCH --ntasks-per-node=1
#SBATCH --cpus-per-task=16
#SBATCH --time=04:00:00
#SBATCH --output=primer-study-%j.log
#SBATCH --requeue
set -euo pipefail

cd "${SLURM_SUBMIT_DIR:-.}"
study="${1:-studies/geometry_search.yaml}"
out="${2:-reports/geometry_search}"
primer="${PRIMER_BINARY:-build/src/cli/primer}"
[ -x "$primer" ] || { echo "study.sbatch: $primer not built (scripts/setup.sh)"; exit 1; }

# Open MPI under Slurm takes the node list from the allocation; idle ranks sleep instead of
# spinning (rank 0 validates the finalists while the others wait for it).
export OMPI_MCA_mpi_yield_when_idle=1
mpirun -np "${SLURM_NTASKS:-1}" --map-by node --bind-to none \
  "$primer" study "$study" --out "$out" --jobs "${SLURM_CPUS_PER_TASK:-1}" --resume
