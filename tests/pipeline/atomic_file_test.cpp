#include "dem/pipeline/formats/atomic_file.hpp"

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <stdexcept>
#include <string>

#include "scenes.hpp"

namespace dem::pipeline {
namespace {

using test::read_whole_file;
using test::ScratchDir;

TEST(AtomicFile, TemporaryIsNextToTheTargetAndNamesThePid) {
  EXPECT_EQ(temporary_path_for("runs/a.h5"), "runs/a.h5.tmp." + std::to_string(::getpid()));
}

TEST(AtomicFile, ReplacesTheTargetAndLeavesNoTemporary) {
  ScratchDir dir;
  const std::string target = dir.file("out.txt");
  write_text_atomically(target, "old\n");
  write_text_atomically(target, "new\n");
  EXPECT_EQ(read_whole_file(target), "new\n");
  EXPECT_FALSE(std::filesystem::exists(temporary_path_for(target)));
  EXPECT_EQ(std::distance(std::filesystem::directory_iterator(dir.path()), {}), 1);
}

TEST(AtomicFile, WriterGetsTheTemporaryPath) {
  ScratchDir dir;
  const std::string target = dir.file("out.bin");
  std::string seen;
  write_atomically(target, [&](const std::string& temporary) {
    seen = temporary;
    std::ofstream(temporary) << "payload";
    EXPECT_FALSE(std::filesystem::exists(target));
  });
  EXPECT_EQ(seen, temporary_path_for(target));
  EXPECT_EQ(read_whole_file(target), "payload");
}

TEST(AtomicFile, AThrowingWriterLeavesTheTargetIntactAndRemovesItsTemporary) {
  ScratchDir dir;
  const std::string target = dir.file("out.txt");
  write_text_atomically(target, "previous");
  EXPECT_THROW(write_atomically(target,
                                [](const std::string& temporary) {
                                  std::ofstream(temporary) << "half of a new fi";
                                  throw std::runtime_error("disk full, say");
                                }),
               std::runtime_error);
  EXPECT_EQ(read_whole_file(target), "previous");
  EXPECT_FALSE(std::filesystem::exists(temporary_path_for(target)));
}

TEST(AtomicFile, AWriterThatCreatesNothingIsAnError) {
  ScratchDir dir;
  const std::string target = dir.file("out.txt");
  try {
    write_atomically(target, [](const std::string&) {});
    FAIL() << "no error";
  } catch (const std::runtime_error& e) {
    EXPECT_EQ(std::string(e.what()),
              "writing " + target + ": the writer did not create " + temporary_path_for(target));
  }
  EXPECT_FALSE(std::filesystem::exists(target));
}

TEST(AtomicFile, ErrorsNameThePathAndTheReason) {
  ScratchDir dir;
  const std::string target = dir.file("no/such/folder/out.txt");
  try {
    write_text_atomically(target, "x");
    FAIL() << "no error";
  } catch (const std::runtime_error& e) {
    EXPECT_EQ(std::string(e.what()),
              "cannot create " + temporary_path_for(target) + ": No such file or directory");
  }
}

TEST(AtomicFile, AppendLineAppendsWholeLines) {
  ScratchDir dir;
  const std::string log = dir.file("events.jsonl");
  append_line(log, R"({"stage":"specimen"})");
  append_line(log, R"({"stage":"consolidate"})");
  append_line(log, "");
  EXPECT_EQ(read_whole_file(log), "{\"stage\":\"specimen\"}\n{\"stage\":\"consolidate\"}\n\n");
}

TEST(AtomicFile, AppendLineRefusesAnEmbeddedNewline) {
  ScratchDir dir;
  const std::string log = dir.file("events.jsonl");
  EXPECT_THROW(append_line(log, "two\nrecords"), std::invalid_argument);
  EXPECT_FALSE(std::filesystem::exists(log));
}

TEST(AtomicFile, AppendLineErrorsNameThePathAndTheReason) {
  ScratchDir dir;
  const std::string log = dir.file("runs/missing/events.jsonl");
  try {
    append_line(log, "{}");
    FAIL() << "no error";
  } catch (const std::runtime_error& e) {
    EXPECT_EQ(std::string(e.what()),
              "cannot open for appending " + log + ": No such file or directory");
  }
}

}  // namespace
}  // namespace dem::pipeline
