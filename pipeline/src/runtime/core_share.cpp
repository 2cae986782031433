#include "dem/pipeline/runtime/core_share.hpp"

#include <fcntl.h>
#include <sys/file.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstdlib>
#include <cstring>
#include <stdexcept>
#include <string>
#include <system_error>

#ifdef _OPENMP
#include <omp.h>
#endif

namespace dem::pipeline {

namespace fs = std::filesystem;

fs::path default_core_registry() {
  if (const char* folder = std::getenv("SANDDEM_CORE_REGISTRY"); folder && *folder) return folder;
  // Not under TMPDIR: stages with different temporary folders share the same cores.
  return fs::path("/tmp") / ("sanddem-stages-" + std::to_string(getuid()));
}

CoreRegistry::CoreRegistry(fs::path folder) : folder_(std::move(folder)) {
  std::error_code error;
  fs::create_directories(folder_, error);
  // Locked under another name first, then renamed: a counter never sees the file unlocked,
  // which it would take for the leftover of an ended stage.
  const fs::path starting = folder_ / (std::to_string(getpid()) + ".starting");
  own_ = folder_ / (std::to_string(getpid()) + ".stage");
  fd_ = ::open(starting.c_str(), O_CREAT | O_RDWR | O_CLOEXEC, 0644);
  if (fd_ < 0 || ::flock(fd_, LOCK_EX | LOCK_NB) != 0 ||
      ::rename(starting.c_str(), own_.c_str()) != 0) {
    const std::string reason = std::strerror(errno);
    if (fd_ >= 0) ::close(fd_);
    fs::remove(starting, error);
    throw std::runtime_error("cannot announce the stage in " + folder_.string() + " (" + reason +
                             "); set SANDDEM_CORE_REGISTRY to a writable folder");
  }
}

CoreRegistry::~CoreRegistry() {
  std::error_code error;
  fs::remove(own_, error);
  ::close(fd_);
}

int CoreRegistry::running() const {
  int count = 0;
  std::error_code error;
  for (fs::directory_iterator it(folder_, error), end; !error && it != end; it.increment(error)) {
    const fs::path& path = it->path();
    if (path.extension() != ".stage") continue;
    if (path == own_) {
      ++count;
      continue;
    }
    const int fd = ::open(path.c_str(), O_RDONLY | O_CLOEXEC);
    if (fd < 0) continue;  // removed meanwhile
    if (::flock(fd, LOCK_SH | LOCK_NB) != 0) {
      ++count;  // its owner holds the lock: running
    } else {
      std::error_code ignored;
      fs::remove(path, ignored);  // the owner ended without removing it
    }
    ::close(fd);
  }
  return count;
}

int shared_threads(int cores, int running, int cap) {
  const int share = std::max(1, cores / std::max(1, running));
  return cap > 0 ? std::min(cap, share) : share;
}

namespace {

void set_team(int threads) {
#ifdef _OPENMP
  omp_set_num_threads(threads);
#else
  (void)threads;
#endif
}

}  // namespace

CoreShare::CoreShare(fs::path registry, int cap, int cores)
    : registry_(std::move(registry)),
      cap_(cap),
      cores_(std::max(1, cores)),
      threads_(shared_threads(cores_, registry_.running(), cap_)),
      counted_(std::chrono::steady_clock::now()),
      since_(counted_) {
  set_team(threads_);
}

int CoreShare::poll(std::chrono::steady_clock::duration interval) {
  const auto now = std::chrono::steady_clock::now();
  if (now - counted_ < interval) return threads_;
  counted_ = now;
  const int threads = shared_threads(cores_, registry_.running(), cap_);
  if (threads != threads_) {
    seconds_[threads_] += std::chrono::duration<double>(now - since_).count();
    since_ = now;
    threads_ = threads;
    set_team(threads_);
  }
  return threads_;
}

std::map<int, double> CoreShare::seconds_by_threads() const {
  std::map<int, double> seconds = seconds_;
  seconds[threads_] +=
      std::chrono::duration<double>(std::chrono::steady_clock::now() - since_).count();
  return seconds;
}

}  // namespace dem::pipeline
