// dem-provenance show|verify|archive: the lineage of a checkpoint (design.md, "Provenance:
// event-sourced").
//   show X.h5                    one block per event, oldest first
//   verify X.h5 [--scratch DIR] [--keep]
//                                replays the lineage from its first event and compares every
//                                state hash with the recorded one
//   archive X.h5... [--out F]    events, configurations, series, hashes and figures in one
//                                .tar.gz
#include <fcntl.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <CLI/CLI.hpp>
#include <cerrno>
#include <chrono>
#include <csignal>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <exception>
#include <filesystem>
#include <fstream>
#include <map>
#include <optional>
#include <set>
#include <sstream>
#include <stdexcept>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "dem/pipeline/formats/atomic_file.hpp"
#include "dem/pipeline/formats/checkpoint.hpp"
#include "dem/pipeline/runtime/build_info.hpp"
#include "dem/pipeline/runtime/stage_declaration.hpp"

extern char** environ;

namespace {

namespace fs = std::filesystem;
using dem::pipeline::LoadedCheckpoint;
using dem::pipeline::read_checkpoint;
using nlohmann::json;

constexpr const char* program_name = "dem-provenance";
// Marks a folder as one that verify replayed into, so that a --scratch folder is reused only
// if it holds nothing but an earlier replay (verify appends to its events.jsonl).
constexpr const char* scratch_marker = ".dem-provenance-replay";

std::string one_line(std::string text) {
  for (char& c : text)
    if (c == '\n' || c == '\r') c = ' ';
  return text;
}

void warn(const std::string& message) {
  std::fprintf(stderr, "%s: warning: %s\n", program_name, one_line(message).c_str());
}

std::string short_hash(const std::string& hash) {
  return hash.substr(0, 12);
}

// A string field of an event, or `fallback` when the event lacks it (older or damaged events
// are still shown, not refused).
std::string text_field(const json& event, const char* key, const std::string& fallback = "-") {
  const auto it = event.find(key);
  if (it == event.end() || it->is_null()) return fallback;
  return it->is_string() ? it->get<std::string>() : it->dump();
}

std::string event_label(size_t k, size_t count, const json& event) {
  return std::to_string(k + 1) + "/" + std::to_string(count) + " " + text_field(event, "stage");
}

// ---- child processes ----------------------------------------------------------------------

class SpawnActions {
 public:
  SpawnActions() { posix_spawn_file_actions_init(&actions_); }
  ~SpawnActions() { posix_spawn_file_actions_destroy(&actions_); }
  SpawnActions(const SpawnActions&) = delete;
  SpawnActions& operator=(const SpawnActions&) = delete;
  posix_spawn_file_actions_t* get() { return &actions_; }

 private:
  posix_spawn_file_actions_t actions_;
};

// Runs `arguments` (arguments[0] is the program) without a shell, stdout and stderr into
// `log_path`. Returns an empty string on exit status 0, else what went wrong in words.
std::string run_process(const std::vector<std::string>& arguments, bool search_path,
                        const std::string& log_path) {
  std::vector<char*> argv;
  for (const std::string& a : arguments) argv.push_back(const_cast<char*>(a.c_str()));
  argv.push_back(nullptr);
  SpawnActions actions;
  if (posix_spawn_file_actions_addopen(actions.get(), STDOUT_FILENO, log_path.c_str(),
                                       O_WRONLY | O_CREAT | O_TRUNC, 0644) != 0 ||
      posix_spawn_file_actions_adddup2(actions.get(), STDOUT_FILENO, STDERR_FILENO) != 0)
    throw std::runtime_error("cannot prepare the redirection of " + arguments[0]);
  pid_t pid = 0;
  const int spawned =
      search_path ? posix_spawnp(&pid, argv[0], actions.get(), nullptr, argv.data(), environ)
                  : posix_spawn(&pid, argv[0], actions.get(), nullptr, argv.data(), environ);
  if (spawned != 0)
    throw std::runtime_error("cannot start " + arguments[0] + ": " + std::strerror(spawned));
  int status = 0;
  while (waitpid(pid, &status, 0) < 0)
    if (errno != EINTR)
      throw std::runtime_error("cannot wait for " + arguments[0] + ": " + std::strerror(errno));
  if (WIFEXITED(status))
    return WEXITSTATUS(status) == 0 ? "" : "exit status " + std::to_string(WEXITSTATUS(status));
  if (WIFSIGNALED(status))
    return std::string("killed by signal ") + std::to_string(WTERMSIG(status)) + " (" +
           strsignal(WTERMSIG(status)) + ")";
  return "ended abnormally";
}

// A stage's one-line reason for failing, from its log: the last line that names an error,
// else the last non-empty line other than CLI11's "Run with --help" hint.
std::string failure_reason_in(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  const std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  std::string last_error, last, current;
  for (const char c : text + "\n") {
    if (c != '\n' && c != '\r') {
      current += c;
      continue;
    }
    if (!current.empty() && current.rfind("Run with --help", 0) != 0) {
      last = current;
      if (current.find("error") != std::string::npos) last_error = current;
    }
    current.clear();
  }
  return last_error.empty() ? last : last_error;
}

fs::path own_directory() {
  std::error_code error;
  const fs::path self = fs::read_symlink("/proc/self/exe", error);
  if (error)
    throw std::runtime_error("cannot find this executable (/proc/self/exe): " + error.message());
  return self.parent_path();
}

fs::path make_temporary_directory(const std::string& prefix) {
  const char* tmpdir = std::getenv("TMPDIR");
  std::string pattern =
      (fs::path(tmpdir && *tmpdir ? tmpdir : "/tmp") / (prefix + ".XXXXXX")).string();
  if (mkdtemp(pattern.data()) == nullptr)
    throw std::runtime_error("cannot create a temporary folder " + pattern + ": " +
                             std::strerror(errno));
  return pattern;
}

// Removes a folder on scope exit, unless released.
class RemoveOnExit {
 public:
  explicit RemoveOnExit(fs::path path) : path_(std::move(path)) {}
  ~RemoveOnExit() {
    if (path_.empty()) return;
    std::error_code ignored;  // best effort: a leftover temporary folder is not an error
    fs::remove_all(path_, ignored);
  }
  RemoveOnExit(const RemoveOnExit&) = delete;
  RemoveOnExit& operator=(const RemoveOnExit&) = delete;
  void release() { path_.clear(); }

 private:
  fs::path path_;
};

// ---- show ---------------------------------------------------------------------------------

std::string hash_transition(const json& event) {
  const std::string in = text_field(event, "input_state_hash", "");
  const std::string out = text_field(event, "output_state_hash", "");
  return (in.empty() ? std::string("(new state)") : short_hash(in)) + " -> " +
         (out.empty() ? std::string("(none)") : short_hash(out));
}

std::string wall_text(const json& event) {
  const auto it = event.find("wall_s");
  if (it == event.end() || !it->is_number()) return "-";
  char text[32];
  std::snprintf(text, sizeof text, "%.3f s", it->get<double>());
  return text;
}

int show(const std::string& path) {
  const LoadedCheckpoint checkpoint = read_checkpoint(path);
  const std::vector<json>& events = checkpoint.extras.events;
  std::printf("%s: %s state %s, experiment '%s', %zu events\n", path.c_str(),
              checkpoint.extras.kind.c_str(), short_hash(checkpoint.state_hash).c_str(),
              checkpoint.extras.experiment.c_str(), events.size());
  for (size_t k = 0; k < events.size(); ++k) {
    const json& e = events[k];
    std::printf("\n[%s]  %s\n", event_label(k, events.size(), e).c_str(),
                text_field(e, "status").c_str());
    std::printf("  executable  %s\n", text_field(e, "executable").c_str());
    std::printf("  arguments   %s\n",
                e.contains("arguments") ? e["arguments"].dump().c_str() : "-");
    std::printf("  state       %s\n", hash_transition(e).c_str());
    std::printf("  files       %s -> %s\n",
                text_field(e, "input", "").empty() ? "(none)" : text_field(e, "input").c_str(),
                text_field(e, "output").c_str());
    std::printf("  wall time   %s, %s steps, %s threads\n", wall_text(e).c_str(),
                text_field(e, "steps").c_str(), text_field(e, "threads").c_str());
    std::printf("  engine      %s (%s, %s)\n", text_field(e, "engine_version").c_str(),
                text_field(e, "compiler").c_str(), text_field(e, "build_flags").c_str());
    std::printf("  utc         %s -> %s on %s\n", text_field(e, "start_utc").c_str(),
                text_field(e, "end_utc").c_str(), text_field(e, "host").c_str());
    if (e.contains("error")) std::printf("  error       %s\n", text_field(e, "error").c_str());
  }
  if (!events.empty() && text_field(events.back(), "output_state_hash") != checkpoint.state_hash)
    warn(path + " holds state " + short_hash(checkpoint.state_hash) +
         ", not the output of its last event (" +
         short_hash(text_field(events.back(), "output_state_hash")) + ")");
  return 0;
}

// ---- verify -------------------------------------------------------------------------------

// Only the pipeline's own stages, found beside this executable: a checkpoint is data, and
// must not be able to make verify run an arbitrary program.
fs::path stage_executable(const json& event, const fs::path& directory, const std::string& label) {
  const std::string name = text_field(event, "executable", "");
  bool plain = name.size() > 4 && name.rfind("dem-", 0) == 0;
  for (const char c : name)
    plain = plain && ((c >= 'a' && c <= 'z') || (c >= '0' && c <= '9') || c == '-');
  if (!plain)
    throw std::runtime_error("event " + label + " names executable '" + name +
                             "', which is not a dem-* stage");
  const fs::path path = directory / name;
  if (::access(path.c_str(), X_OK) != 0)
    throw std::runtime_error("event " + label + " needs " + path.string() +
                             ", which is not there (is it built?)");
  return path;
}

// The command-line flags that reproduce an event's recorded "arguments", as the stage's
// declaration (stages/declarations.json) spells them.
std::vector<std::string> argument_flags(const json& event, const json& arguments,
                                        const std::string& label) {
  try {
    return dem::pipeline::replay_words(
        dem::pipeline::stage_declaration(text_field(event, "executable", "")), arguments);
  } catch (const std::invalid_argument& e) {
    throw std::runtime_error("event " + label + ": " + e.what());
  }
}

// A folder that verify may write into: new, empty, or an earlier replay.
fs::path prepare_scratch(const std::string& requested) {
  const fs::path dir = requested;
  std::error_code error;
  if (fs::exists(dir, error)) {
    if (!fs::is_directory(dir))
      throw std::runtime_error("--scratch " + requested + " is not a folder");
    if (!fs::is_empty(dir) && !fs::exists(dir / scratch_marker))
      throw std::runtime_error("--scratch " + requested +
                               " is neither empty nor an earlier replay; refusing to write there");
    // The replay's own log: it should record this replay only.
    fs::remove(dir / "events.jsonl", error);
  } else if (!fs::create_directories(dir, error)) {
    throw std::runtime_error("cannot create --scratch " + requested + ": " + error.message());
  }
  return dir;
}

struct Replay {
  std::string hash;   // state hash of the replayed checkpoint
  std::string error;  // why the replay did not produce one; empty when it did
  double wall_s = 0.0;
};

Replay replay_event(const json& event, size_t k, const std::string& label, const fs::path& dir,
                    const fs::path& bin_dir) {
  const fs::path executable = stage_executable(event, bin_dir, label);
  if (!event.contains("config") || !event["config"].is_object())
    throw std::runtime_error("event " + label + " records no configuration");
  const std::string index = std::to_string(k);
  const fs::path config = dir / ("config_" + index + ".json");
  const fs::path output = dir / ("state_" + index + ".h5");
  dem::pipeline::write_text_atomically(config.string(), event["config"].dump(2) + "\n");

  std::vector<std::string> command = {executable.string(), "--config", config.string(), "--out",
                                      output.string()};
  if (k > 0) {
    command.push_back("--in");
    command.push_back((dir / ("state_" + std::to_string(k - 1) + ".h5")).string());
  }
  command.push_back("--events");
  command.push_back((dir / "events.jsonl").string());
  const json arguments = event.value("arguments", json::object());
  for (std::string& flag : argument_flags(event, arguments, label))
    command.push_back(std::move(flag));
  if (arguments.contains("from_csv") && !fs::exists(arguments["from_csv"].get<std::string>()))
    throw std::runtime_error("event " + label + " imports " +
                             arguments["from_csv"].get<std::string>() +
                             ", which is not found from the current folder");

  Replay replay;
  const auto start = std::chrono::steady_clock::now();
  const std::string log = (dir / ("log_" + index + ".txt")).string();
  const std::string failure = run_process(command, false, log);
  replay.wall_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  if (!failure.empty()) {
    replay.error = executable.filename().string() + " " + failure + ": " + failure_reason_in(log);
    return replay;
  }
  try {
    replay.hash = read_checkpoint(output.string()).state_hash;
  } catch (const std::exception& e) {
    replay.error = e.what();
  }
  return replay;
}

int verify(const std::string& path, const std::string& scratch_request, bool keep) {
  const LoadedCheckpoint checkpoint = read_checkpoint(path);
  const std::vector<json>& events = checkpoint.extras.events;
  if (events.empty()) throw std::runtime_error(path + " records no provenance events");
  if (events.front().contains("input_state_hash"))
    throw std::runtime_error(path + ": the first event (" + text_field(events.front(), "stage") +
                             ") starts from an input state, so the lineage cannot be replayed");
  const fs::path bin_dir = own_directory();

  const std::string this_engine = dem::pipeline::engine_version();
  std::set<std::string> warned_versions;
  for (const json& e : events) {
    const std::string recorded = text_field(e, "engine_version");
    if (recorded != this_engine && warned_versions.insert(recorded).second)
      warn("events recorded by engine " + recorded + " are replayed with engine " + this_engine +
           ": a mismatch below may be a change of the engine, not of the data");
  }
  if (this_engine.find("dirty") != std::string::npos)
    warn("this build (" + this_engine + ") has uncommitted changes");

  const bool own_scratch = scratch_request.empty();
  const fs::path dir =
      own_scratch ? make_temporary_directory("dem-provenance") : prepare_scratch(scratch_request);
  RemoveOnExit cleanup(dir);
  if (keep || !own_scratch) cleanup.release();
  dem::pipeline::write_text_atomically((dir / scratch_marker).string(), "replay of " + path + "\n");

  std::printf("replaying %zu events of %s in %s\n", events.size(), path.c_str(), dir.c_str());
  bool all_match = true;
  for (size_t k = 0; k < events.size(); ++k) {
    const json& event = events[k];
    const std::string label = event_label(k, events.size(), event);
    const std::string expected = text_field(event, "output_state_hash", "");
    const std::string status = text_field(event, "status");
    if (status != "ok") {
      std::printf("✗ %s: recorded status '%s', not a completed stage\n", label.c_str(),
                  status.c_str());
      all_match = false;
      break;
    }
    // The recorded chain: each stage read what the previous one wrote.
    if (k > 0) {
      const std::string input = text_field(event, "input_state_hash", "");
      const std::string previous = text_field(events[k - 1], "output_state_hash", "");
      if (input != previous) {
        std::printf("✗ %s: input hash chain broken: expected %s got %s\n", label.c_str(),
                    previous.c_str(), input.c_str());
        all_match = false;
      }
    }
    std::fflush(stdout);
    const Replay replay = replay_event(event, k, label, dir, bin_dir);
    const std::string what =
        text_field(event, "executable") + " " + event.value("arguments", json::object()).dump();
    if (!replay.error.empty()) {
      std::printf("✗ %s %s: replay failed: %s\n", label.c_str(), what.c_str(),
                  one_line(replay.error).c_str());
      all_match = false;
      break;
    }
    if (replay.hash != expected) {
      std::printf("✗ %s %s: expected %s got %s\n", label.c_str(), what.c_str(), expected.c_str(),
                  replay.hash.c_str());
      all_match = false;
      // Every later stage starts from this state: replaying them would only repeat the news.
      break;
    }
    std::printf("✓ %s %s %s (%.2f s)\n", label.c_str(), what.c_str(),
                short_hash(replay.hash).c_str(), replay.wall_s);
  }
  if (all_match) {
    const std::string last = text_field(events.back(), "output_state_hash", "");
    if (last == checkpoint.state_hash) {
      std::printf("✓ %s holds the state of its last event %s\n", path.c_str(),
                  short_hash(last).c_str());
    } else {
      std::printf("✗ %s: holds state expected %s got %s\n", path.c_str(), last.c_str(),
                  checkpoint.state_hash.c_str());
      all_match = false;
    }
  }
  if (keep || !own_scratch)
    std::printf("replay kept in %s\n", dir.c_str());
  else if (!all_match)
    std::printf("(--keep keeps the replay's configurations, states and logs)\n");
  std::printf("%s\n", all_match ? "verified: the lineage reproduces every recorded state"
                                : "FAILED: the lineage does not reproduce its recorded states");
  return all_match ? 0 : 1;
}

// ---- archive ------------------------------------------------------------------------------

// A file or folder name for the archive: letters, digits, '.', '_', '-' only.
std::string safe_name(const std::string& text) {
  std::string name;
  for (const char c : text)
    name += ((c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || (c >= '0' && c <= '9') ||
             c == '.' || c == '_' || c == '-')
                ? c
                : '_';
  if (name.empty() || name == "." || name == "..") name = "unnamed";
  return name;
}

std::string series_csv(const dem::pipeline::CheckpointExtras::Series& series) {
  std::string text;
  for (size_t c = 0; c < series.columns.size(); ++c) text += (c > 0 ? "," : "") + series.columns[c];
  text += '\n';
  char value[40];
  for (const std::vector<double>& row : series.rows) {
    for (size_t c = 0; c < row.size(); ++c) {
      std::snprintf(value, sizeof value, "%.17g", row[c]);
      if (c > 0) text += ',';
      text += value;
    }
    text += '\n';
  }
  return text;
}

void write_file(const fs::path& path, const std::string& text) {
  std::ofstream out(path, std::ios::binary);
  out << text;
  out.close();
  if (!out) throw std::runtime_error("cannot write " + path.string());
}

// One checkpoint's part of the archive, in `folder`.
void stage_checkpoint(const std::string& path, const LoadedCheckpoint& checkpoint,
                      const fs::path& folder) {
  fs::create_directories(folder / "series");
  const std::vector<json>& events = checkpoint.extras.events;
  std::string events_text;
  for (const json& e : events) events_text += e.dump() + "\n";
  write_file(folder / "events.jsonl", events_text);
  for (size_t k = 0; k < events.size(); ++k)
    if (events[k].contains("config"))
      write_file(folder / ("config_" + std::to_string(k) + ".json"),
                 events[k]["config"].dump(2) + "\n");
  const auto& series = checkpoint.extras.series;
  for (size_t k = 0; k < series.size(); ++k)
    write_file(folder / "series" / (std::to_string(k) + "_" + safe_name(series[k].name) + ".csv"),
               series_csv(series[k]));
  // State hashes are over the dynamic state, not the file bytes: sha256sum cannot check them,
  // dem-inspect and dem-provenance verify can.
  std::string hashes = "# file state_hash (SHA-256 of the dynamic state, not of the file)\n";
  hashes += fs::path(path).filename().string() + " " + checkpoint.state_hash + "\n";
  for (const json& e : events)
    hashes += "# event " + text_field(e, "stage") + ": " + text_field(e, "output") + " " +
              text_field(e, "output_state_hash") + "\n";
  write_file(folder / "hashes.txt", hashes);
}

std::string default_archive_path(const std::string& first_input, const std::string& experiment) {
  fs::path dir = fs::path(first_input).parent_path();
  return (dir / (safe_name(experiment.empty() ? "lineage" : experiment) + "-archive.tar.gz"))
      .string();
}

// "x.tar.gz" -> "x": the folder the archive unpacks into.
std::string archive_root_name(const std::string& out) {
  std::string name = fs::path(out).filename().string();
  for (const char* suffix : {".tar.gz", ".tgz", ".gz", ".tar"}) {
    const std::string s = suffix;
    if (name.size() > s.size() && name.compare(name.size() - s.size(), s.size(), s) == 0) {
      name.resize(name.size() - s.size());
      break;
    }
  }
  return safe_name(name);
}

int archive(const std::vector<std::string>& inputs, std::string out) {
  // Everything is read (and verified) before anything is written.
  std::vector<LoadedCheckpoint> checkpoints;
  for (const std::string& path : inputs) checkpoints.push_back(read_checkpoint(path));
  if (out.empty())
    out = default_archive_path(inputs.front(), checkpoints.front().extras.experiment);
  const fs::path out_dir = fs::path(out).parent_path();
  if (!out_dir.empty() && !fs::is_directory(out_dir))
    throw std::runtime_error("--out " + out + ": folder " + out_dir.string() + " does not exist");

  const fs::path staging = make_temporary_directory("dem-archive");
  RemoveOnExit cleanup(staging);
  const std::string root = archive_root_name(out);
  std::set<fs::path> used_folders, copied_figures;
  std::string index = "# folder state_hash checkpoint\n";
  for (size_t i = 0; i < inputs.size(); ++i) {
    const LoadedCheckpoint& checkpoint = checkpoints[i];
    const fs::path experiment_dir =
        fs::path("runs") /
        safe_name(checkpoint.extras.experiment.empty() ? "unknown" : checkpoint.extras.experiment);
    const std::string stem = safe_name(fs::path(inputs[i]).stem().string());
    // Two inputs of one experiment with the same name (from different folders) stay apart.
    fs::path folder = experiment_dir / stem;
    for (int copy = 2; used_folders.count(folder) > 0; ++copy)
      folder = experiment_dir / (stem + "-" + std::to_string(copy));
    used_folders.insert(folder);
    stage_checkpoint(inputs[i], checkpoint, staging / root / folder);
    index += folder.string() + " " + checkpoint.state_hash + " " + inputs[i] + "\n";

    const fs::path figures = fs::absolute(inputs[i]).parent_path() / "figures";
    if (fs::is_directory(figures) && copied_figures.insert(fs::weakly_canonical(figures)).second) {
      const fs::path target = staging / root / experiment_dir / "figures";
      if (fs::exists(target))
        warn("figures of " + figures.string() + " skipped: " + experiment_dir.string() +
             "/figures already holds another folder's figures");
      else
        fs::copy(figures, target, fs::copy_options::recursive);
    }
  }
  write_file(staging / root / "inputs.txt", index);

  const std::string log = (staging / "tar.log").string();
  dem::pipeline::write_atomically(out, [&](const std::string& temporary) {
    // Sorted names and fixed owners: the same inputs give the same member list and metadata.
    const std::string failure = run_process(
        {"tar", "--create", "--gzip", "--file", temporary, "--directory", staging.string(),
         "--sort=name", "--owner=0", "--group=0", "--numeric-owner", root},
        true, log);
    if (!failure.empty())
      throw std::runtime_error("tar " + failure + ": " + failure_reason_in(log));
  });
  std::printf("wrote %s (%zu checkpoint%s)\n", out.c_str(), inputs.size(),
              inputs.size() == 1 ? "" : "s");
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"dem-provenance: show, verify (by replay) and archive the lineage of checkpoints"};
  app.require_subcommand(1);

  std::string show_path;
  CLI::App* show_command = app.add_subcommand("show", "print the lineage, one block per event");
  show_command->add_option("checkpoint", show_path, "checkpoint (HDF5)")->required();

  std::string verify_path, scratch;
  bool keep = false;
  CLI::App* verify_command = app.add_subcommand(
      "verify", "replay the lineage from its first event and compare every state hash");
  verify_command->add_option("checkpoint", verify_path, "checkpoint (HDF5)")->required();
  verify_command->add_option("--scratch", scratch,
                             "replay in this folder (new, empty or an earlier replay) and keep it "
                             "(default: a temporary folder)");
  verify_command->add_flag("--keep", keep, "keep the temporary replay folder");

  std::vector<std::string> archive_paths;
  std::string archive_out;
  CLI::App* archive_command = app.add_subcommand(
      "archive", "bundle events, configurations, series, hashes and figures into one .tar.gz");
  archive_command->add_option("checkpoints", archive_paths, "checkpoints (HDF5)")->required();
  archive_command->add_option("--out", archive_out,
                              "tarball to write (default: <experiment>-archive.tar.gz beside "
                              "the first checkpoint)");
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return app.exit(e) == 0 ? 0 : 2;
  }
  try {
    if (show_command->parsed()) return show(show_path);
    if (verify_command->parsed()) return verify(verify_path, scratch, keep);
    return archive(archive_paths, archive_out);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "%s: error: %s\n", program_name, one_line(e.what()).c_str());
    return 1;
  }
}
