#include "dem/pipeline/formats/atomic_file.hpp"

#include <fcntl.h>
#include <signal.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <filesystem>
#include <stdexcept>

namespace dem::pipeline {

namespace {

[[noreturn]] void raise_errno(const std::string& what, const std::string& path, int error) {
  throw std::runtime_error(what + " " + path + ": " + std::strerror(error));
}

// Closes a descriptor on scope exit unless close_now() already did.
class Descriptor {
 public:
  explicit Descriptor(int fd) : fd_(fd) {}
  ~Descriptor() {
    if (fd_ >= 0) ::close(fd_);
  }
  Descriptor(const Descriptor&) = delete;
  Descriptor& operator=(const Descriptor&) = delete;
  int get() const { return fd_; }
  // Closes now and reports the result: close() is where some file systems report write errors.
  int close_now() {
    const int status = ::close(fd_);
    fd_ = -1;
    return status;
  }

 private:
  int fd_;
};

void write_all(int fd, const char* data, size_t size, const std::string& path) {
  while (size > 0) {
    const ssize_t written = ::write(fd, data, size);
    if (written < 0) {
      if (errno == EINTR) continue;
      raise_errno("cannot write", path, errno);
    }
    data += written;
    size -= static_cast<size_t>(written);
  }
}

void sync_file(const std::string& path) {
  Descriptor fd(::open(path.c_str(), O_RDONLY | O_CLOEXEC));
  if (fd.get() < 0) raise_errno("cannot open for syncing", path, errno);
  if (::fsync(fd.get()) != 0) raise_errno("cannot sync to disk", path, errno);
  if (fd.close_now() != 0) raise_errno("cannot close", path, errno);
}

// Makes a rename durable: the new directory entry is only on disk once the directory is synced.
void sync_directory_of(const std::string& path) {
  const std::filesystem::path parent = std::filesystem::path(path).parent_path();
  const std::string directory = parent.empty() ? std::string(".") : parent.string();
  Descriptor fd(::open(directory.c_str(), O_RDONLY | O_DIRECTORY | O_CLOEXEC));
  if (fd.get() < 0) raise_errno("cannot open directory for syncing", directory, errno);
  // Some file systems cannot sync directories (EINVAL); their renames are as durable as it gets.
  if (::fsync(fd.get()) != 0 && errno != EINVAL)
    raise_errno("cannot sync directory", directory, errno);
}

// Removes the temporaries "<path>.tmp.<pid>" that writers killed mid-write (SIGKILL, OOM killer)
// left behind: their process is gone, so no rename will ever pick them up, and each would
// otherwise stay as large as a checkpoint. One whose process may still run (kill() says it
// exists, or that we may not signal it) belongs to another writer and is left alone. Best
// effort: nothing here may fail the write itself.
void remove_stale_temporaries(const std::string& path) {
  namespace fs = std::filesystem;
  const fs::path target(path);
  const fs::path directory = target.has_parent_path() ? target.parent_path() : fs::path(".");
  const std::string prefix = target.filename().string() + ".tmp.";
  std::error_code ec;
  for (fs::directory_iterator it(directory, ec), end; !ec && it != end; it.increment(ec)) {
    const std::string name = it->path().filename().string();
    if (name.size() <= prefix.size() || name.compare(0, prefix.size(), prefix) != 0) continue;
    const std::string digits = name.substr(prefix.size());
    // pid_t is 32-bit; more than 9 digits is no temporary of ours.
    if (digits.size() > 9 || digits.find_first_not_of("0123456789") != std::string::npos) continue;
    const pid_t pid = static_cast<pid_t>(std::stol(digits));
    if (pid <= 0 || pid == ::getpid()) continue;
    if (::kill(pid, 0) != 0 && errno == ESRCH) ::unlink(it->path().c_str());
  }
}

}  // namespace

std::string temporary_path_for(const std::string& path) {
  return path + ".tmp." + std::to_string(static_cast<long long>(::getpid()));
}

void write_atomically(const std::string& path,
                      const std::function<void(const std::string& tmp_path)>& writer) {
  if (path.empty()) throw std::invalid_argument("write_atomically: empty path");
  const std::string temporary = temporary_path_for(path);
  // A leftover from an earlier process that had our pid and crashed: not ours to keep.
  ::unlink(temporary.c_str());
  remove_stale_temporaries(path);
  try {
    writer(temporary);
    if (::access(temporary.c_str(), F_OK) != 0)
      throw std::runtime_error("writing " + path + ": the writer did not create " + temporary);
    sync_file(temporary);
    if (::rename(temporary.c_str(), path.c_str()) != 0)
      raise_errno("cannot rename " + temporary + " to", path, errno);
  } catch (...) {
    ::unlink(temporary.c_str());
    throw;
  }
  sync_directory_of(path);
}

void write_text_atomically(const std::string& path, std::string_view text) {
  write_atomically(path, [&](const std::string& temporary) {
    Descriptor fd(::open(temporary.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0666));
    if (fd.get() < 0) raise_errno("cannot create", temporary, errno);
    write_all(fd.get(), text.data(), text.size(), temporary);
    if (fd.close_now() != 0) raise_errno("cannot close", temporary, errno);
  });
}

void append_line(const std::string& path, std::string_view line) {
  if (line.find('\n') != std::string_view::npos)
    throw std::invalid_argument("append_line " + path +
                                ": the line contains a newline (one record per line)");
  std::string record(line);
  record.push_back('\n');
  Descriptor fd(::open(path.c_str(), O_WRONLY | O_APPEND | O_CREAT | O_CLOEXEC, 0666));
  if (fd.get() < 0) raise_errno("cannot open for appending", path, errno);
  write_all(fd.get(), record.data(), record.size(), path);
  if (::fsync(fd.get()) != 0) raise_errno("cannot sync to disk", path, errno);
  if (fd.close_now() != 0) raise_errno("cannot close", path, errno);
}

}  // namespace dem::pipeline
