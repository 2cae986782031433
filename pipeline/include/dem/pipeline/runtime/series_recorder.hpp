#pragma once
// The sampled time series every stage records: one row per sampling step, the same columns in
// every stage so that a lineage's series concatenate.
#include <string>
#include <vector>

#include "dem/measure.hpp"
#include "dem/pipeline/formats/checkpoint.hpp"

namespace dem::pipeline {

// Column names, units in the README: step, time (s), strain_zx (-), stresses (Pa,
// compression-positive), energies (J), rates (1/s). The energy ledger columns (boundary work,
// slip, rolling and damping heat, J) are cumulative since the scene was made; energy_closure is
// (change of kinetic + strain energy + heat - boundary work) since the stage's first sample,
// over max(|boundary work|, energy at the first sample): > 0 means energy created.
const std::vector<std::string>& series_columns();

struct SampleContext {
  double strain_zx = 0.0;   // engineering shear strain of the stage's convention
  double shear_rate = 0.0;  // 1/s, current boundary shear rate
  // The inertial number column: I = rate d / sqrt(p / rho) at the sample's own p'.
  double inertial_rate = 0.0;     // 1/s, the largest boundary rate (shear or normal)
  double mean_diameter = 0.0;     // m
  double inertial_density = 0.0;  // kg/m^3 (scaled density)
};

class SeriesRecorder {
 public:
  explicit SeriesRecorder(std::string stage_name);
  // Measures `s` (forces must be current) and appends one row; returns the measurements.
  const dem::Measurements& record(const dem::System& s, const SampleContext& context);
  CheckpointExtras::Series& series() { return series_; }
  const dem::Measurements& last() const { return last_; }

 private:
  double energy_closure(const dem::System& s, const dem::Measurements& m);

  CheckpointExtras::Series series_;
  dem::Measurements last_;
  bool has_start_ = false;
  double start_mechanical_ = 0.0;  // J
  dem::EnergyLedger start_ledger_;
};

}  // namespace dem::pipeline
