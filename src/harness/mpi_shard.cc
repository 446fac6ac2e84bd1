#include "harness/mpi_shard.h"

#include <algorithm>
#include <climits>
#include <cstdlib>
#include <stdexcept>
#include <string>

#include "offroad/error.h"

#ifdef OFFROAD_HAVE_MPI
// the C API only: the deprecated C++ bindings would pull in their own symbols and warnings
#define OMPI_SKIP_MPICXX 1
#define MPICH_SKIP_MPICXX 1
#include <mpi.h>
#endif

namespace offroad {

namespace {
// The rank count the launcher announced (OpenMPI's mpirun, or a PMI launcher such as Slurm's srun);
// 1 when not started by one.
int launcher_size() {
  for (const char* name : {"OMPI_COMM_WORLD_SIZE", "PMI_SIZE"})
    if (const char* value = std::getenv(name)) return std::max(1, std::atoi(value));
  return 1;
}
}  // namespace

#ifdef OFFROAD_HAVE_MPI

namespace {
void finalize_at_exit() {
  int finalized = 0;
  MPI_Finalized(&finalized);
  if (!finalized) MPI_Finalize();
}
}  // namespace

ProcessGroup process_group() {
  static const ProcessGroup group = [] {
    ProcessGroup g;
    if (launcher_size() <= 1) return g;
    int initialized = 0;
    MPI_Initialized(&initialized);
    if (!initialized) {
      // only the calling thread talks to MPI; the episode workers never do
      int provided = 0;
      MPI_Init_thread(nullptr, nullptr, MPI_THREAD_FUNNELED, &provided);
      std::atexit(finalize_at_exit);
    }
    MPI_Comm_rank(MPI_COMM_WORLD, &g.rank);
    MPI_Comm_size(MPI_COMM_WORLD, &g.size);
    return g;
  }();
  return group;
}

std::vector<std::string> gather_lines_at_root(const std::vector<std::string>& mine) {
  const ProcessGroup group = process_group();
  if (group.size == 1) return mine;
  // one newline-separated buffer per rank: records are JSON lines, which hold no raw newline
  std::string buffer;
  for (const auto& line : mine) buffer += line + '\n';
  if (buffer.size() > static_cast<size_t>(INT_MAX))
    throw std::length_error("MPI gather: rank " + std::to_string(group.rank) + " has over 2 GB of records");
  int length = static_cast<int>(buffer.size());
  std::vector<int> lengths(group.rank == 0 ? group.size : 0), offsets;
  MPI_Gather(&length, 1, MPI_INT, lengths.data(), 1, MPI_INT, 0, MPI_COMM_WORLD);
  std::string all;
  if (group.rank == 0) {
    long long total = 0;
    for (int l : lengths) {
      offsets.push_back(static_cast<int>(total));
      total += l;
    }
    if (total > INT_MAX) throw std::length_error("MPI gather: over 2 GB of records");
    all.resize(static_cast<size_t>(total));
  }
  MPI_Gatherv(buffer.data(), length, MPI_CHAR, all.data(), lengths.data(), offsets.data(), MPI_CHAR, 0, MPI_COMM_WORLD);
  std::vector<std::string> lines;
  size_t begin = 0;
  while (begin < all.size()) {
    const size_t end = all.find('\n', begin);
    lines.push_back(all.substr(begin, end - begin));
    begin = end + 1;
  }
  return lines;
}

#else

ProcessGroup process_group() {
  if (launcher_size() > 1)
    throw InputError("started by mpirun with " + std::to_string(launcher_size()) +
                     " ranks, but this offroad was built without MPI (install libopenmpi-dev and reconfigure); "
                     "use --shard i/N and `offroad merge` instead");
  return {};
}

std::vector<std::string> gather_lines_at_root(const std::vector<std::string>& mine) { return mine; }

#endif

}  // namespace offroad
