#include "dem/pipeline/runtime/series_recorder.hpp"

#include <algorithm>
#include <cmath>

namespace dem::pipeline {

const std::vector<std::string>& series_columns() {
  static const std::vector<std::string> columns = {"step",
                                                   "time",
                                                   "strain_zx",
                                                   "sxx",
                                                   "syy",
                                                   "szz",
                                                   "sxy",
                                                   "sxz",
                                                   "syz",
                                                   "p",
                                                   "tau",
                                                   "sigma_zz",
                                                   "wall_sigma_zz",
                                                   "wall_tau",
                                                   "p_viscous",
                                                   "tau_viscous",
                                                   "void_ratio",
                                                   "coordination",
                                                   "coordination_walls",
                                                   "mechanical_coordination",
                                                   "P_s",
                                                   "P_r",
                                                   "P_s_tol",
                                                   "P_r_tol",
                                                   "kinetic_energy",
                                                   "strain_energy",
                                                   "inertial_number",
                                                   "shear_rate",
                                                   "max_overlap_ratio",
                                                   "unbalanced_ratio",
                                                   "contacts",
                                                   "boundary_work",
                                                   "slip_heat",
                                                   "rolling_heat",
                                                   "damping_heat",
                                                   "energy_closure"};
  return columns;
}

SeriesRecorder::SeriesRecorder(std::string stage_name) {
  series_.name = std::move(stage_name);
  series_.columns = series_columns();
}

double SeriesRecorder::energy_closure(const dem::System& s, const dem::Measurements& m) {
  const double mechanical = m.kinetic_energy + m.strain_energy;
  if (!has_start_) {
    start_mechanical_ = mechanical;
    start_ledger_ = s.energy;
    has_start_ = true;
  }
  const double work = s.energy.boundary_work - start_ledger_.boundary_work;
  const double heat = s.energy.dissipated() - start_ledger_.dissipated();
  const double scale = std::max({std::abs(work), start_mechanical_, 1e-300});
  return (mechanical - start_mechanical_ + heat - work) / scale;
}

const dem::Measurements& SeriesRecorder::record(const dem::System& s, const SampleContext& c) {
  last_ = dem::measure(s);
  const dem::Measurements& m = last_;
  series_.rows.push_back(
      {static_cast<double>(s.step),
       s.time,
       c.strain_zx,
       m.stress(0, 0),
       m.stress(1, 1),
       m.stress(2, 2),
       m.stress(0, 1),
       m.stress(0, 2),
       m.stress(1, 2),
       m.p,
       m.tau,
       m.stress(2, 2),
       m.wall_sigma_zz,
       m.wall_tau,
       m.p_viscous,
       m.tau_viscous,
       m.void_ratio,
       m.coordination,
       m.coordination_with_walls,
       m.mechanical_coordination,
       m.sliding_fraction,
       m.rolling_fraction,
       m.sliding_fraction_tol,
       m.rolling_fraction_tol,
       m.kinetic_energy,
       m.strain_energy,
       dem::inertial_number(c.inertial_rate, c.mean_diameter, c.inertial_density, m.p),
       c.shear_rate,
       m.max_overlap_ratio,
       m.mean_unbalanced_ratio,
       static_cast<double>(m.grain_contacts),
       s.energy.boundary_work,
       s.energy.slip,
       s.energy.rolling_slip,
       s.energy.damping,
       energy_closure(s, m)});
  return last_;
}

}  // namespace dem::pipeline
