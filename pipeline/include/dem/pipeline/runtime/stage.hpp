#pragma once
// The common main of every loading stage: command line (the fixed CLI contract of design.md),
// configuration, input checkpoint, the stage's protocol, the output checkpoint and the
// provenance event. A stage is its declaration and a small StageSpec; everything else is done
// here once.
#include <CLI/CLI.hpp>
#include <functional>
#include <memory>
#include <optional>
#include <stdexcept>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "dem/pipeline/configuration/stage_settings.hpp"
#include "dem/pipeline/formats/checkpoint.hpp"
#include "dem/pipeline/runtime/carried_state.hpp"
#include "dem/pipeline/runtime/core_share.hpp"
#include "dem/stability_guard.hpp"

namespace dem::pipeline {

// What a stage's protocol works on.
struct StageRun {
  std::string stage;                      // e.g. "cyclic"
  nlohmann::json config;                  // the fully resolved experiment configuration
  nlohmann::json arguments;               // stage-specific arguments, as recorded
  std::optional<LoadedCheckpoint> input;  // absent for stages that create a state
  dem::System system;                     // the state to advance (the input's, if any)
  CheckpointExtras extras;                // carried forward; the stage adds its series
  // What the input left for this stage, and what this stage leaves for the next: written into
  // extras.controller with the output.
  CarriedState carried;
  std::string output_kind;                            // set by the protocol
  uint64_t steps_run = 0;                             // set by the protocol
  nlohmann::json summary = nlohmann::json::object();  // stage results for the event
  // Largest |energy closure| of the stage's series (set by LoadingLoop::finish); in the event's
  // summary as "energy_closure".
  std::optional<double> energy_closure;
  // numerics.share_cores outside Slurm: the thread count follows the stages running beside
  // this one (LoadingLoop::advance polls it). Otherwise the stage is only announced, so that
  // sharing stages count it.
  std::unique_ptr<CoreShare> core_share;
  std::unique_ptr<CoreRegistry> announcement;
};

// A stage's code. What it is (arguments, input and output kinds, description) is its entry in
// stages/declarations.json, found by the executable's name.
struct StageSpec {
  std::string executable;  // e.g. "dem-cyclic"
  // Optional check of the stage arguments against the configuration before anything runs,
  // after the checks the declaration states.
  std::function<void(const StageRun&)> validate;
  std::function<void(StageRun&)> protocol;
};

// A run that must stop because its state can no longer be trusted (a stability guard tripped)
// or its control gave up (a servo that did not converge). stage_main reports the trip on one
// line, writes the state to diagnostic_path(--out) and fails; the output is never written.
class GuardTripped : public std::runtime_error {
 public:
  explicit GuardTripped(dem::GuardTrip trip)
      : std::runtime_error(trip.message()), trip_(std::move(trip)) {}
  const dem::GuardTrip& trip() const { return trip_; }

 private:
  dem::GuardTrip trip_;
};

// "<out>.diagnostic.h5": where a failed stage leaves its last state, never the output name.
std::string diagnostic_path(const std::string& out_path);

// Runs a stage; returns the process exit code (0 success, 1 failure, 2 bad command line).
int stage_main(int argc, char** argv, const StageSpec& spec);

// Helpers for protocols.
int configured_threads(const nlohmann::json& config);
// Sets the material and numerics of the run's system from the configuration: skin from
// skin_fraction x mean diameter, density scaling, and dt = dt_factor x critical estimate. An
// input whose time step was set with the same dt_factor and density scaling keeps it, so a
// stage split into two runs steps exactly as one. Refuses a dt_factor above 1 unless
// numerics.force_dt is set, naming both time steps. Records the basis in run.carried.
void apply_numerics(StageRun& run);
// A state made from nothing (before System::initialize): density scaling, skin and dt from
// `numerics` as apply_numerics sets them, computed on this state. It records no basis, so the
// next stage derives its step from the state it is given.
void set_new_state_numerics(dem::System& s, const StageNumerics& numerics);
// The stability limits of numerics.max_overlap_fraction and numerics.max_energy_creation.
dem::GuardLimits guard_limits(const nlohmann::json& config);
// The contact-law identity recorded in /model.
nlohmann::json model_identity(const dem::Material& m);

}  // namespace dem::pipeline
