// Stages on one machine share its cores: each announces itself with a locked file, and a
// sharing stage takes cores / running stages threads.
#include "dem/pipeline/runtime/core_share.hpp"

#include <fcntl.h>
#include <gtest/gtest.h>
#include <signal.h>
#include <sys/file.h>
#include <sys/wait.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <string>

namespace dem::pipeline {
namespace {

namespace fs = std::filesystem;

fs::path fresh_folder(const std::string& name) {
  const fs::path folder = fs::temp_directory_path() /
                          ("sanddem-core-share-test-" + std::to_string(getpid()) + "-" + name);
  fs::remove_all(folder);
  return folder;
}

// Another stage, as a process that holds the lock of its announcement until killed. It only
// makes system calls between fork and its end.
pid_t start_other_stage(const fs::path& folder) {
  const std::string path = (folder / "other.stage").string();
  int ready[2];
  if (pipe(ready) != 0) return -1;
  const pid_t child = fork();
  if (child == 0) {
    const int fd = ::open(path.c_str(), O_CREAT | O_RDWR, 0644);
    const char ok = fd >= 0 && ::flock(fd, LOCK_EX) == 0 ? 'y' : 'n';
    if (::write(ready[1], &ok, 1) != 1) _exit(1);
    for (;;) pause();
  }
  char ok = 'n';
  if (::read(ready[0], &ok, 1) != 1 || ok != 'y') return -1;
  ::close(ready[0]);
  ::close(ready[1]);
  return child;
}

void stop(pid_t child) {
  kill(child, SIGKILL);
  waitpid(child, nullptr, 0);
}

TEST(CoreShare, TheCoresAreSharedEvenlyAndCappedByTheConfiguredThreads) {
  EXPECT_EQ(shared_threads(2, 1, 0), 2);
  EXPECT_EQ(shared_threads(2, 2, 0), 1);
  EXPECT_EQ(shared_threads(2, 3, 0), 1);  // never fewer than one
  EXPECT_EQ(shared_threads(16, 3, 0), 5);
  EXPECT_EQ(shared_threads(16, 1, 4), 4);
  EXPECT_EQ(shared_threads(1, 0, 0), 1);
}

TEST(CoreShare, ARunningStageIsCountedAndAnEndedOneIsNot) {
  const fs::path folder = fresh_folder("count");
  CoreRegistry own(folder);
  EXPECT_EQ(own.running(), 1);
  const pid_t other = start_other_stage(folder);
  ASSERT_GT(other, 0);
  EXPECT_EQ(own.running(), 2);
  // Killed, it cannot remove its file: the released lock says it ended.
  stop(other);
  EXPECT_EQ(own.running(), 1);
  EXPECT_FALSE(fs::exists(folder / "other.stage"));
  {
    std::ofstream(folder / "never-locked.stage") << "";
    std::ofstream(folder / "notes.txt") << "not an announcement";
  }
  EXPECT_EQ(own.running(), 1);
  EXPECT_TRUE(fs::exists(folder / "notes.txt"));
  fs::remove_all(folder);
}

TEST(CoreShare, AStageGivesUpCoresWhileAnotherRunsAndTakesThemBack) {
  const fs::path folder = fresh_folder("poll");
  CoreShare share(folder, 0, 2);
  EXPECT_EQ(share.threads(), 2);
  const pid_t other = start_other_stage(folder);
  ASSERT_GT(other, 0);
  EXPECT_EQ(share.poll(std::chrono::seconds(3600)), 2);  // counted at most once per interval
  EXPECT_EQ(share.poll(std::chrono::seconds(0)), 1);
  stop(other);
  EXPECT_EQ(share.poll(std::chrono::seconds(0)), 2);
  const auto seconds = share.seconds_by_threads();
  EXPECT_EQ(seconds.size(), 2u);
  EXPECT_TRUE(seconds.count(1) && seconds.count(2));
  fs::remove_all(folder);
}

TEST(CoreShare, AFolderThatCannotBeMadeIsAClearError) {
  const fs::path folder = fresh_folder("file");
  std::ofstream(folder) << "a file, not a folder";
  try {
    CoreRegistry registry(folder / "registry");
    FAIL() << "no error";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find((folder / "registry").string()), std::string::npos)
        << e.what();
    EXPECT_NE(std::string(e.what()).find("SANDDEM_CORE_REGISTRY"), std::string::npos) << e.what();
  }
  fs::remove(folder);
}

}  // namespace
}  // namespace dem::pipeline
