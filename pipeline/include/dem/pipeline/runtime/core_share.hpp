#pragma once
// The cores of one machine shared among the stages running on it. make -j2 runs a DAG's
// branches side by side, but a chain (specimen -> consolidation -> a -> b ...) runs one stage
// at a time; a stage with numerics.share_cores takes the cores the others leave and gives
// them back when make starts another. Thread counts never change a bit of the state, so a
// stage may change its team between two steps.
//
// Every stage announces itself with a file in a machine-wide folder, locked (flock) for as long
// as it runs: the lock ends with the process, however it ends, so a crashed stage is never
// counted. Under Slurm the job's CPUs are the stage's share and nothing is counted.
#include <chrono>
#include <filesystem>
#include <map>

namespace dem::pipeline {

// $SANDDEM_CORE_REGISTRY, else /tmp/sanddem-stages-<uid> (whatever TMPDIR says).
std::filesystem::path default_core_registry();

class CoreRegistry {
 public:
  // Announces this process in `folder` (created if missing). Throws std::runtime_error with the
  // path when the folder cannot be made or written.
  explicit CoreRegistry(std::filesystem::path folder);
  ~CoreRegistry();
  CoreRegistry(const CoreRegistry&) = delete;
  CoreRegistry& operator=(const CoreRegistry&) = delete;

  // Processes announced and still running, this one included; removes the files of those that
  // ended without removing their own.
  int running() const;

 private:
  std::filesystem::path folder_, own_;
  int fd_ = -1;
};

// Threads for one of `running` stages on `cores` cores, at most `cap` (0: no cap).
int shared_threads(int cores, int running, int cap);

class CoreShare {
 public:
  // cap: numerics.threads (0: every core); cores: the CPUs this process may run on.
  CoreShare(std::filesystem::path registry, int cap, int cores);
  int threads() const { return threads_; }
  // Re-counts the running stages at most once per `interval` of wall time and sets the
  // OpenMP team of the next parallel regions; returns the thread count to use from now on.
  int poll(std::chrono::steady_clock::duration interval = std::chrono::seconds(1));
  // Wall seconds spent at each thread count so far.
  std::map<int, double> seconds_by_threads() const;

 private:
  CoreRegistry registry_;
  int cap_, cores_, threads_;
  std::chrono::steady_clock::time_point counted_, since_;
  std::map<int, double> seconds_;
};

}  // namespace dem::pipeline
