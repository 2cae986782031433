#pragma once
// Files that are either entirely old or entirely new: a crash or an error while writing leaves
// the previous file in place. And append-only line logs (JSONL) whose lines are never torn.
#include <functional>
#include <string>
#include <string_view>

namespace dem::pipeline {

// "<path>.tmp.<pid>": next to the target, so that the final rename stays on one file system
// (and is therefore atomic), and distinct per process, so concurrent writers do not collide.
std::string temporary_path_for(const std::string& path);

// Calls writer(temporary) to produce the complete file under the temporary name, flushes it to
// disk, then renames it over `path`. If the writer or any step throws, the temporary is removed,
// `path` is left as it was, and the exception propagates. Errors name the path and the reason.
void write_atomically(const std::string& path,
                      const std::function<void(const std::string& tmp_path)>& writer);

// write_atomically() for a text (or any byte) payload.
void write_text_atomically(const std::string& path, std::string_view text);

// Appends `line` plus a newline to `path` (created if missing) with one O_APPEND write, then
// fsyncs, so that concurrent appenders never interleave within a line. `line` must not contain
// a newline: one record per line is what makes the log JSONL.
void append_line(const std::string& path, std::string_view line);

}  // namespace dem::pipeline
