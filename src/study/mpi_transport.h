#pragma once

/// @file
/// The MPI transport of the study runner (runner.h): built when CMake finds MPI (Open MPI on
/// Debian: libopenmpi-dev, openmpi-bin), so that `mpirun -np N primer study ...` runs one
/// study over N processes with the records of one process. Rank 0 opens the results store
/// and writes every record; ranks > 0 run the tasks with id % N == rank and send each record
/// to rank 0 as it finishes (tag 1), then "done" (tag 2). Rank 0 receives on its own thread
/// (MPI_THREAD_SERIALIZED, every MPI call under one mutex).

#include <memory>

#include "study/runner.h"

namespace primer::study {

/// True if this build has MPI.
bool HaveMpi();

/// The transport if this process was started by an MPI launcher (mpirun sets
/// OMPI_COMM_WORLD_SIZE / PMI_SIZE) and MPI is built in, else null. Initializes MPI; the
/// returned object finalizes it when destroyed. A launcher's environment without MPI built
/// in throws primer::Error (the study would otherwise run N times into one directory).
std::unique_ptr<Transport> MakeMpiTransport();

}  // namespace primer::study
