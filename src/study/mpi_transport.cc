#include "study/mpi_transport.h"

#include <chrono>
#include <cstdlib>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include "common/error.h"

#ifdef PRIMER_HAVE_MPI
#include <mpi.h>
#endif

namespace primer::study {

namespace {

bool UnderLauncher() {
  const char* size = std::getenv("OMPI_COMM_WORLD_SIZE");
  if (size == nullptr) size = std::getenv("PMI_SIZE");
  return size != nullptr && std::atoi(size) >= 1;
}

#ifdef PRIMER_HAVE_MPI
constexpr int kTagRecord = 1;
constexpr int kTagDone = 2;
constexpr int kTagFinish = 3;

class MpiTransport : public Transport {
 public:
  MpiTransport() {
    int provided = 0;
    MPI_Init_thread(nullptr, nullptr, MPI_THREAD_SERIALIZED, &provided);
    PRIMER_THROW_UNLESS(provided >= MPI_THREAD_SERIALIZED,
                        "MPI: this MPI library does not support MPI_THREAD_SERIALIZED");
    MPI_Comm_rank(MPI_COMM_WORLD, &rank_);
    MPI_Comm_size(MPI_COMM_WORLD, &size_);
  }
  // Rank 0 tells every other rank to finish; they wait for it by polling with sleeps, not in
  // a collective (Open MPI's busy wait would take a core from rank 0's validations).
  ~MpiTransport() override {
    char nothing = 0;
    if (rank_ == 0) {
      for (int r = 1; r < size_; ++r) MPI_Send(&nothing, 0, MPI_CHAR, r, kTagFinish, MPI_COMM_WORLD);
    } else {
      for (;;) {
        int flag = 0;
        MPI_Iprobe(0, kTagFinish, MPI_COMM_WORLD, &flag, MPI_STATUS_IGNORE);
        if (flag) break;
        std::this_thread::sleep_for(std::chrono::milliseconds(5));
      }
      MPI_Recv(&nothing, 0, MPI_CHAR, 0, kTagFinish, MPI_COMM_WORLD, MPI_STATUS_IGNORE);
    }
    MPI_Finalize();
  }
  int rank() const override { return rank_; }
  int size() const override { return size_; }

  std::string Broadcast(const std::string& text) override {
    std::lock_guard<std::mutex> lock(mutex_);
    long long n = static_cast<long long>(text.size());
    MPI_Bcast(&n, 1, MPI_LONG_LONG, 0, MPI_COMM_WORLD);
    std::string out = rank_ == 0 ? text : std::string(static_cast<std::size_t>(n), '\0');
    // In pieces: MPI counts are int.
    constexpr long long kChunk = 1 << 30;
    for (long long at = 0; at < n; at += kChunk) {
      const int count = static_cast<int>(std::min(kChunk, n - at));
      MPI_Bcast(out.data() + at, count, MPI_CHAR, 0, MPI_COMM_WORLD);
    }
    return out;
  }

  void SendRecord(const std::string& line) override {
    std::lock_guard<std::mutex> lock(mutex_);
    MPI_Send(line.data(), static_cast<int>(line.size()), MPI_CHAR, 0, kTagRecord,
             MPI_COMM_WORLD);
  }

  void SendDone() override {
    std::lock_guard<std::mutex> lock(mutex_);
    char nothing = 0;
    MPI_Send(&nothing, 0, MPI_CHAR, 0, kTagDone, MPI_COMM_WORLD);
  }

  int Receive(std::vector<std::string>* lines, bool wait) override {
    for (;;) {
      {
        std::lock_guard<std::mutex> lock(mutex_);
        bool got = false;
        for (;;) {
          int flag = 0;
          MPI_Status status;
          MPI_Iprobe(MPI_ANY_SOURCE, MPI_ANY_TAG, MPI_COMM_WORLD, &flag, &status);
          if (flag && status.MPI_TAG == kTagFinish) break;
          if (!flag) break;
          int count = 0;
          MPI_Get_count(&status, MPI_CHAR, &count);
          std::string text(static_cast<std::size_t>(count), '\0');
          MPI_Recv(text.data(), count, MPI_CHAR, status.MPI_SOURCE, status.MPI_TAG,
                   MPI_COMM_WORLD, MPI_STATUS_IGNORE);
          if (status.MPI_TAG == kTagDone) {
            ++done_;
          } else {
            lines->push_back(std::move(text));
          }
          got = true;
        }
        if (got || !wait) return done_;
      }
      // Nothing yet: a short sleep, so the rank's own worker threads keep the cores.
      std::this_thread::sleep_for(std::chrono::milliseconds(2));
    }
  }

 private:
  std::mutex mutex_;
  int rank_ = 0;
  int size_ = 1;
  int done_ = 0;
};
#endif

}  // namespace

bool HaveMpi() {
#ifdef PRIMER_HAVE_MPI
  return true;
#else
  return false;
#endif
}

std::unique_ptr<Transport> MakeMpiTransport() {
  if (!UnderLauncher()) return nullptr;
#ifdef PRIMER_HAVE_MPI
  return std::make_unique<MpiTransport>();
#else
  PRIMER_THROW("this primer was built without MPI, but it runs under an MPI launcher "
               "(OMPI_COMM_WORLD_SIZE or PMI_SIZE is set); rebuild with libopenmpi-dev "
               "installed, or run without mpirun");
#endif
}

}  // namespace primer::study
