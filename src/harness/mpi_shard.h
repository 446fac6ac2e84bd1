// One evaluation across the ranks of an MPI job (`mpirun -n N offroad eval ...`): each rank runs the
// episodes of its shard (rank r of N is shard r/N, the --shard rule) and sends its records to rank 0,
// which writes the files a single process would. The MPI code is in mpi_shard.cc behind
// OFFROAD_HAVE_MPI (set when CMake finds MPI); without it every process is rank 0 of 1.
#pragma once

#include <string>
#include <vector>

namespace offroad {

/// This process's place in the MPI job that started it.
struct ProcessGroup {
  int rank = 0;
  int size = 1;
};

/// The MPI job this process is part of: MPI is initialised on the first call when the launcher's
/// environment (OMPI_COMM_WORLD_SIZE, PMI_SIZE) says there are several ranks, and finalised at exit.
/// Outside mpirun, rank 0 of 1. Throws InputError when started with several ranks by a binary built
/// without MPI, which would otherwise run the whole evaluation once per rank.
ProcessGroup process_group();

/// Rank 0 receives every rank's lines, rank 0's first, then rank 1's, ...; the other ranks get an
/// empty vector. Collective: every rank calls it the same number of times in the same order.
std::vector<std::string> gather_lines_at_root(const std::vector<std::string>& mine);

}  // namespace offroad
