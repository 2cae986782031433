#pragma once
// The step loop shared by the loading stages: forces, stability checks and sampling on their
// steps only, the stage's control, then the leap-frog update. Checks and sampling read the
// state and never change it.
#include <optional>
#include <string>

#include "dem/boundary_control.hpp"
#include "dem/pipeline/configuration/stage_settings.hpp"
#include "dem/pipeline/runtime/progress.hpp"
#include "dem/pipeline/runtime/series_recorder.hpp"
#include "dem/pipeline/runtime/stage.hpp"

namespace dem::pipeline {

class LoadingLoop {
 public:
  // `settings` are the stage's numerics, read once at its start (loop_settings());
  // `strain_reference` is the boundary shear displacement (m) at which gamma_zx = 0.
  LoadingLoop(StageRun& run, const LoopSettings& settings, std::string series_name,
              double strain_reference);

  dem::System& system() { return run_.system; }
  // Forces at the current step; checks the stability every numerics.guard_interval steps
  // (throws GuardTripped) and records a sample when one is due.
  void compute_forces();
  // Runs the stability checks now (forces must be current); throws GuardTripped on a trip.
  void check_stability();
  // Stops the stage: keeps the series so far for the diagnostic file, throws GuardTripped.
  [[noreturn]] void fail(dem::GuardTrip trip);
  // Leap-frog update with whatever boundary rates the control has set.
  void advance();
  // Records a sample now (forces must be current).
  const dem::Measurements& sample();
  // Appends the series to the checkpoint's lineage. Protocols stop after compute_forces(),
  // sample(), advance(): the stored state then holds x_{n+1}, v_{n+1/2} and the contact
  // history of step n, exactly what the next stage's first step expects. Checks the state
  // that will be written first (throws GuardTripped).
  void finish();

  double strain() const;                     // gamma_zx relative to the reference
  double inertial_number(double p) const;    // for the current boundary shear rate
  double quasi_static_rate(double p) const;  // strain rate that gives max_inertial_number at p
  // Refuses a configured shear rate whose inertial number at the consolidation stress p'0
  // (the current p' if none is recorded) exceeds numerics.max_inertial_number, naming the
  // key, both numbers and p'0.
  void check_quasi_static(double rate, const std::string& rate_key) const;
  // Magnitude of the boundary shear rate (1/s) that `control` asks for at mean stress p (Pa):
  // the fixed rate, or min(max rate, I_target / (d sqrt(rho / max(p, floor)))) with the same
  // d and (scaled) rho as inertial_number(). A pure function of p and the state's grains.
  double controlled_shear_rate(const ShearRateControl& control, double p) const;
  // In the inertial mode, call right after compute_forces(): when that step took a scheduled
  // sample, sets the boundary shear rate to direction x controlled_shear_rate(its p') through
  // set_rates (affine), so the rate is a function of the sampled state only and a run split at
  // a sampling step continues exactly. Returns whether it set a rate.
  bool adapt_shear_rate(const ShearRateControl& control, int direction);
  bool sampled_this_step() const { return sampled_this_step_; }
  const dem::Measurements& last() const { return recorder_.last(); }
  double last_sample_strain() const { return last_sample_strain_; }  // gamma_zx of last()
  Progress& progress() { return progress_; }
  uint64_t steps() const { return steps_; }

 private:
  // Puts the series' final energy closure in the stage summary; warns when it is above
  // the settings' energy_closure_warning.
  void report_energy_closure();

  StageRun& run_;
  SeriesRecorder recorder_;
  Progress progress_;
  const LoopSettings settings_;
  uint64_t since_sample_ = 0;
  double last_sample_strain_ = 0.0;
  uint64_t steps_ = 0;
  double strain_reference_;
  double mean_diameter_;
  double density_;  // scaled density used in the inertial number
  bool sampled_this_step_ = false;
  // Taken at the first force evaluation: a restored checkpoint has no forces yet, and the
  // strain and kinetic energy need them.
  std::optional<dem::EnergyBaseline> baseline_;
};

// Mean stress p' and tau_zx from the Love stress (Pa).
struct StressState {
  dem::Mat3 sigma;
  double p, tau;
};
StressState stress_state(const dem::System& s);

}  // namespace dem::pipeline
