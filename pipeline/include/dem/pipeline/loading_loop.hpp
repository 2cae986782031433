#pragma once
// The step loop shared by the loading stages: forces, sampling on sampling steps only, the
// stage's control, then the leap-frog update. Sampling reads the state and never changes it.
#include <string>

#include "dem/boundary_control.hpp"
#include "dem/pipeline/progress.hpp"
#include "dem/pipeline/series_recorder.hpp"
#include "dem/pipeline/stage.hpp"

namespace dem::pipeline {

class LoadingLoop {
 public:
  // `strain_reference` is the boundary shear displacement (m) at which gamma_zx = 0.
  LoadingLoop(StageRun& run, std::string series_name, double strain_reference);

  dem::System& system() { return run_.system; }
  // Forces at the current step; records a sample when one is due.
  void compute_forces();
  // Leap-frog update with whatever boundary rates the control has set.
  void advance();
  // Records a sample now (forces must be current).
  const dem::Measurements& sample();
  // Appends the series to the checkpoint's lineage. Protocols stop after compute_forces(),
  // sample(), advance(): the stored state then holds x_{n+1}, v_{n+1/2} and the contact
  // history of step n, exactly what the next stage's first step expects.
  void finish();

  double strain() const;                     // gamma_zx relative to the reference
  double inertial_number(double p) const;    // for the current boundary shear rate
  double quasi_static_rate(double p) const;  // strain rate that gives max_inertial_number at p
  // Refuses a configured shear rate whose inertial number at the consolidation stress p'0
  // (the current p' if none is recorded) exceeds numerics.max_inertial_number, naming the
  // key, both numbers and p'0.
  void check_quasi_static(double rate, const std::string& rate_key) const;
  const dem::Measurements& last() const { return recorder_.last(); }
  Progress& progress() { return progress_; }
  uint64_t steps() const { return steps_; }

 private:
  StageRun& run_;
  SeriesRecorder recorder_;
  Progress progress_;
  uint64_t sample_interval_;
  uint64_t since_sample_ = 0;
  uint64_t steps_ = 0;
  double strain_reference_;
  double mean_diameter_;
  double density_;  // scaled density used in the inertial number
  double max_inertial_;
  bool sampled_this_step_ = false;
};

// Mean stress p' and tau_zx from the Love stress (Pa).
struct StressState {
  dem::Mat3 sigma;
  double p, tau;
};
StressState stress_state(const dem::System& s);

}  // namespace dem::pipeline
