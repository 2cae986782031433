#include "dem/pipeline/runtime/stage.hpp"

#include "dem/pipeline/configuration/stage_settings.hpp"

#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <ctime>
#include <filesystem>
#include <iostream>
#include <stdexcept>

#include "dem/measure.hpp"
#include "dem/pipeline/configuration/config.hpp"
#include "dem/pipeline/configuration/stage_settings.hpp"
#include "dem/pipeline/formats/atomic_file.hpp"
#include "dem/pipeline/formats/state_hash.hpp"
#include "dem/pipeline/formats/xdmf.hpp"
#include "dem/pipeline/runtime/build_info.hpp"
#include "dem/pipeline/runtime/clock.hpp"
#include "dem/pipeline/runtime/stage_arguments.hpp"
#include "dem/pipeline/runtime/stage_declaration.hpp"
#include "dem/pipeline/runtime/termination.hpp"
#include "dem/time_step.hpp"

#ifdef _OPENMP
#include <omp.h>
#endif

namespace dem::pipeline {

namespace fs = std::filesystem;

int configured_threads(const nlohmann::json& config) {
  const int64_t t = numerics_settings(config).threads;
#ifdef _OPENMP
  return t > 0 ? static_cast<int>(t) : omp_get_num_procs();
#else
  (void)t;
  return 1;
#endif
}

namespace {

// dt = dt_factor x critical_time_step, refused above the estimate unless force_dt says so.
double checked_time_step(const StageNumerics& n, double critical) {
  if (n.dt_factor > 1.0 && !n.force_dt) {
    char buf[256];
    std::snprintf(buf, sizeof buf,
                  "numerics.dt_factor = %g gives dt = %.4g s above the critical estimate %.4g s "
                  "(set numerics.force_dt to run anyway)",
                  n.dt_factor, n.dt_factor * critical, critical);
    throw std::invalid_argument(buf);
  }
  return n.dt_factor * critical;
}

}  // namespace

void set_new_state_numerics(dem::System& s, const StageNumerics& n) {
  s.numerics.mass_scale = n.density_scaling;
  s.numerics.skin = n.skin_fraction * dem::mean_grain_diameter(s.particles);
  s.numerics.dt = checked_time_step(n, dem::critical_time_step(s));
  s.numerics.sliding_dashpot_fraction = n.dt_factor;
}

void apply_numerics(StageRun& run) {
  dem::System& s = run.system;
  const nlohmann::json& config = run.config;
  const StageNumerics n = numerics_settings(config);
  s.material = material_from(config);
  s.set_mass_scale(n.density_scaling);
  const double skin = n.skin_fraction * dem::mean_grain_diameter(s.particles);
  // The restored list holds the pairs within the input's skin, and the rebuild criterion
  // trusts the list to hold those within this one: with a larger skin and the input's list,
  // pairs between the two skins could come into contact unlisted. A smaller skin needs no new
  // list, and the same fraction gives the same skin up to the round-off of the mean diameter's
  // sum (the particles are re-ordered at rebuilds): neither rebuilds, so a stage keeps its bits.
  const bool larger_skin = run.input && skin > s.numerics.skin * (1.0 + 1e-12);
  s.numerics.skin = skin;
  if (larger_skin) s.rebuild();
  // A weakly damped, nearly frictionless law runs at the smaller step its accuracy needs
  // (dem::accurate_dt_factor); the basis records the factor used.
  const double dt_factor = dem::accurate_dt_factor(n.dt_factor, s.material.mu, s.material.beta_n);
  const double dt = checked_time_step(n, dem::critical_time_step(s)) * (dt_factor / n.dt_factor);
  const StepBasis basis{dt_factor, s.numerics.mass_scale};
  const bool same_basis = run.input && s.numerics.dt > 0 && run.carried.dt_basis == basis;
  if (!same_basis) s.numerics.dt = dt;
  s.numerics.sliding_dashpot_fraction = n.dt_factor;
  run.carried.dt_basis = basis;
}

dem::GuardLimits guard_limits(const nlohmann::json& config) {
  return loop_settings(config).limits;
}

std::string diagnostic_path(const std::string& out_path) {
  return out_path + ".diagnostic.h5";
}

nlohmann::json model_identity(const dem::Material& m) {
  return {{"law", "rolling-resistance linear (paper Eqs 1-10)"},
          {"parts",
           {"linear normal spring", m.beta_n > 0 ? "normal dashpot" : "no normal dashpot",
            "Coulomb shear spring", m.beta_s > 0 ? "shear dashpot" : "no shear dashpot",
            m.has_rolling() ? "rolling spring with slider" : "no rolling resistance"}},
          {"density", m.density},
          {"kn", m.kn},
          {"ks", m.ks},
          {"mu", m.mu},
          {"mu_r", m.mu_r},
          {"beta_n", m.beta_n},
          {"beta_s", m.beta_s},
          {"dashpot_mode", static_cast<int>(m.dashpot_mode)}};
}

namespace {

std::string hostname() {
  char buf[256] = {0};
  if (gethostname(buf, sizeof buf - 1) != 0) return "unknown";
  return buf;
}

// A stage launched by Slurm (srun, sbatch) records its job and node, so that a cluster run's
// provenance leads back to the scheduler's accounting and logs.
void record_slurm_job(nlohmann::json& event) {
  const char* job = std::getenv("SLURM_JOB_ID");
  if (job == nullptr || *job == '\0') return;
  event["slurm_job_id"] = job;
  if (const char* step = std::getenv("SLURM_STEP_ID")) event["slurm_step_id"] = step;
  if (const char* node = std::getenv("SLURMD_NODENAME")) event["slurm_node"] = node;
}

std::string default_events_path(const std::string& out) {
  fs::path dir = fs::path(out).parent_path();
  if (dir.empty()) dir = ".";
  return (dir / "events.jsonl").string();
}

// One line: the first line of a message, so that stderr stays one line per failure.
std::string one_line(std::string s) {
  for (char& c : s)
    if (c == '\n' || c == '\r') c = ' ';
  return s;
}

// The state at a guard trip, for a post-mortem in dem-inspect or ParaView: written beside the
// output under a name no stage reads, with the failed event as the last of its lineage. A
// failure here is reported and does not hide the trip itself.
void write_diagnostic(const StageDeclaration& d, StageRun& run, const std::string& in_path,
                      const std::string& out_path, nlohmann::json& event) {
  const std::string path = diagnostic_path(out_path);
  try {
    if (!in_path.empty() && fs::exists(path) && fs::exists(in_path) &&
        fs::equivalent(path, in_path))
      throw std::invalid_argument(path + " is the input checkpoint");
    CheckpointExtras extras = run.extras;
    extras.controller = carried_state_json(run.carried);
    extras.kind = "diagnostic";
    extras.model = model_identity(run.system.material);
    nlohmann::json logged = event;
    logged["diagnostic"] = path;
    extras.events.push_back(logged);
    write_checkpoint(path, run.system, extras);
    write_xdmf_sidecar_or_warn(path, run.system, d.executable);
    event["diagnostic"] = path;
    std::fprintf(stderr, "[%s] wrote the state at the failure to %s\n", d.stage.c_str(),
                 path.c_str());
  } catch (const std::exception& e) {
    std::fprintf(stderr, "%s: error: could not write the diagnostic state: %s\n",
                 d.executable.c_str(), one_line(e.what()).c_str());
    event["diagnostic_error"] = one_line(e.what());
  }
}

void start_core_sharing(StageRun& run, int threads) {
  if (std::getenv("SLURM_JOB_ID")) return;  // the job's CPUs are the stage's share
  const fs::path registry = default_core_registry();
  try {
    const StageNumerics n = numerics_settings(run.config);
    if (n.share_cores) {
      const int cap = static_cast<int>(n.threads);
#ifdef _OPENMP
      const int cores = omp_get_num_procs();
#else
      const int cores = 1;
#endif
      run.core_share = std::make_unique<CoreShare>(registry, cap, cores);
    } else {
      run.announcement = std::make_unique<CoreRegistry>(registry);
    }
  } catch (const std::runtime_error& e) {
    // Sharing is about speed, never about the result: run on the configured threads.
    std::fprintf(stderr, "[%s] warning: %s; running on %d thread(s) without sharing\n",
                 run.stage.c_str(), one_line(e.what()).c_str(), threads);
  }
}

void record_core_sharing(const StageRun& run, nlohmann::json& event) {
  if (!run.core_share) return;
  nlohmann::json seconds = nlohmann::json::object();
  for (const auto& [threads, s] : run.core_share->seconds_by_threads())
    seconds[std::to_string(threads)] = s;
  event["wall_s_by_threads"] = seconds;
}

// The command line every stage shares (design.md's CLI contract).
struct StagePaths {
  std::string config, in, out, events;
  std::vector<std::string> overrides;
};

void add_common_options(CLI::App& app, const StageDeclaration& d, StagePaths& paths) {
  app.add_option("--config", paths.config, "experiment configuration (JSON)")->required();
  if (d.needs_input) app.add_option("--in", paths.in, "input checkpoint (HDF5)")->required();
  app.add_option("--out", paths.out, "output checkpoint (HDF5), written atomically")->required();
  app.add_option("--set", paths.overrides,
                 "override a configuration value: dotted.key=JSON (repeatable)");
  app.add_option("--events", paths.events,
                 "append-only provenance log (default: events.jsonl beside --out)");
}

// Fail before hours of computing, not after: the output must not be the input, nor a folder,
// and its folder must exist and be writable.
void refuse_unwritable_output(const StagePaths& paths) {
  if (!paths.in.empty() && fs::exists(paths.out) && fs::exists(paths.in) &&
      fs::equivalent(paths.in, paths.out))
    throw std::invalid_argument("--out " + paths.out + " is the input checkpoint");
  if (fs::is_directory(paths.out))
    throw std::invalid_argument("--out " + paths.out + " is a folder, not a checkpoint file");
  fs::path dir = fs::path(paths.out).parent_path();
  if (dir.empty()) dir = ".";
  if (!fs::is_directory(dir) || access(dir.c_str(), W_OK) != 0)
    throw std::runtime_error(paths.out + ": the output folder " + dir.string() +
                             " does not exist or is not writable");
}

// The configuration, the threads and, for a stage that continues a state, its input of a kind
// the declaration accepts.
void prepare_run(StageRun& run, const StageDeclaration& d, const StagePaths& paths,
                 nlohmann::json& event) {
  run.config = load_experiment(paths.config, paths.overrides);
  event["config"] = run.config;
  event["experiment"] = run.config["name"];
  int threads = configured_threads(run.config);
#ifdef _OPENMP
  omp_set_num_threads(threads);
#endif
  start_core_sharing(run, threads);
  if (run.core_share) threads = run.core_share->threads();
  event["threads"] = threads;
  if (d.needs_input) {
    run.input = read_checkpoint(paths.in);
    const std::string& kind = run.input->extras.kind;
    // Whatever a stage accepts, the state of a failed run is no result to continue from.
    if (kind == "diagnostic")
      throw std::invalid_argument(paths.in +
                                  " is the diagnostic state of a failed stage (see its last "
                                  "provenance event), not a result: inspect it with dem-inspect");
    check_input_kind(d, kind, paths.in);
    event["input_state_hash"] = run.input->state_hash;
    run.system = run.input->system;
    run.extras = run.input->extras;
  }
  run.carried =
      carried_state_from(run.extras.controller, paths.in.empty() ? "the new state" : paths.in);
  run.extras.experiment = string_at(run.config, "name");
  check_declared_arguments(d, run.arguments, run.input ? run.input->extras.kind : "");
}

double seconds_since(std::chrono::steady_clock::time_point start) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
}

// The output checkpoint and its event, after the protocol ran.
void write_result(StageRun& run, const StageDeclaration& d, const StagePaths& paths,
                  nlohmann::json& event, std::chrono::steady_clock::time_point wall_start) {
  const auto declares = [&](const std::string& kind) {
    return std::find(d.output_kinds.begin(), d.output_kinds.end(), kind) != d.output_kinds.end();
  };
  if (!declares(run.output_kind) &&
      !(declares("input") && run.input && run.output_kind == run.input->extras.kind))
    throw std::logic_error(d.executable + " wrote a '" + run.output_kind +
                           "' state, which stages/declarations.json does not declare");
  run.extras.kind = run.output_kind;
  run.extras.controller = carried_state_json(run.carried);
  run.extras.model = model_identity(run.system.material);
  const std::string output_hash = state_hash(run.system);
  event["output_state_hash"] = output_hash;
  event["steps"] = run.steps_run;
  event["summary"] = run.summary;
  if (run.energy_closure) event["summary"]["energy_closure"] = *run.energy_closure;
  if (run.system.numerics.step_cuts > 0) {
    // The scene densified past the step the stage began with (System::numerics).
    event["summary"]["step_cuts"] = run.system.numerics.step_cuts;
    event["summary"]["dt_end_s"] = run.system.numerics.dt;
    std::fprintf(stderr, "[%s] the sliding dashpots' limit cut the step %llu times, to %.4g s\n",
                 d.stage.c_str(), static_cast<unsigned long long>(run.system.numerics.step_cuts),
                 run.system.numerics.dt);
  }
  event["end_utc"] = utc_now();
  event["wall_s"] = seconds_since(wall_start);
  record_core_sharing(run, event);
  event["status"] = "ok";
  run.extras.events.push_back(event);
  write_checkpoint(paths.out, run.system, run.extras);
  write_xdmf_sidecar_or_warn(paths.out, run.system, d.executable);
  append_line(paths.events, event.dump());
  std::fprintf(stderr, "[%s] wrote %s (%s, state %s) in %s s\n", d.stage.c_str(), paths.out.c_str(),
               run.output_kind.c_str(), output_hash.substr(0, 12).c_str(),
               std::to_string(event["wall_s"].get<double>()).c_str());
}

// A failed stage: one line on stderr, the failed event in the log, the state at a guard trip
// as a diagnostic checkpoint; returns the exit status.
int record_failure(const std::exception& e, StageRun& run, const StageDeclaration& d,
                   const StagePaths& paths, nlohmann::json& event,
                   std::chrono::steady_clock::time_point wall_start) {
  const std::string message = one_line(e.what());
  std::fprintf(stderr, "%s: error: %s\n", d.executable.c_str(), message.c_str());
  event["status"] = "failed";
  event["error"] = message;
  // 0: refused before its first step (a bad setting), not stopped on the way.
  event["steps"] = run.steps_run;
  record_core_sharing(run, event);
  event["end_utc"] = utc_now();
  event["wall_s"] = seconds_since(wall_start);
  const auto* terminated = dynamic_cast<const Terminated*>(&e);
  if (terminated) event["signal"] = terminated->signal();
  // A stage stopped by a signal exits as a process killed by it would.
  const int exit_status = terminated ? 128 + terminated->signal() : 1;
  if (const auto* tripped = dynamic_cast<const GuardTripped*>(&e)) {
    const dem::GuardTrip& t = tripped->trip();
    // NaN and inf have no JSON form; the text of the message keeps them.
    const auto json_number = [](double x) {
      return std::isfinite(x) ? nlohmann::json(x) : nlohmann::json(std::to_string(x));
    };
    event["guard"] = {{"step", t.step},
                      {"where", t.where},
                      {"quantity", t.quantity},
                      {"value", json_number(t.value)},
                      {"limit", json_number(t.limit)},
                      {"detail", t.detail}};
    write_diagnostic(d, run, paths.in, paths.out, event);
  }
  // Where the output folder itself is missing, that was the error: there is no log to add to.
  std::filesystem::path log_folder = std::filesystem::path(paths.events).parent_path();
  if (log_folder.empty()) log_folder = ".";
  std::error_code folder_error;
  if (!std::filesystem::is_directory(log_folder, folder_error)) return exit_status;
  try {
    append_line(paths.events, event.dump(-1, ' ', false, nlohmann::json::error_handler_t::replace));
  } catch (const std::exception& log_error) {
    std::fprintf(stderr, "%s: error: could not record the failure: %s\n", d.executable.c_str(),
                 one_line(log_error.what()).c_str());
  }
  return exit_status;
}

}  // namespace

int stage_main(int argc, char** argv, const StageSpec& spec) {
  const StageDeclaration* declared = nullptr;
  try {
    declared = &stage_declaration(spec.executable);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "%s: error: %s\n", spec.executable.c_str(), one_line(e.what()).c_str());
    return 1;
  }
  const StageDeclaration& d = *declared;
  CLI::App app{d.executable + ": " + d.description};
  StagePaths paths;
  add_common_options(app, d, paths);
  const DeclaredOptions stage_arguments(app, d);
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return app.exit(e) == 0 ? 0 : 2;
  }
  if (paths.events.empty()) paths.events = default_events_path(paths.out);
  catch_termination_signals();

  const auto wall_start = std::chrono::steady_clock::now();
  nlohmann::json event = {{"stage", d.stage},
                          {"executable", d.executable},
                          {"engine_version", engine_version()},
                          {"compiler", compiler()},
                          {"build_flags", build_flags()},
                          {"host", hostname()},
                          {"start_utc", utc_now()},
                          {"arguments", stage_arguments.recorded()},
                          {"input", paths.in},
                          {"output", paths.out}};
  record_slurm_job(event);
  StageRun run;
  run.stage = d.stage;
  run.arguments = event["arguments"];
  try {
    refuse_unwritable_output(paths);
    prepare_run(run, d, paths, event);
    if (spec.validate) spec.validate(run);
    spec.protocol(run);
    write_result(run, d, paths, event, wall_start);
    return 0;
  } catch (const std::exception& e) {
    return record_failure(e, run, d, paths, event, wall_start);
  }
}

}  // namespace dem::pipeline
