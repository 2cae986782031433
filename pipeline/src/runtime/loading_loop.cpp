#include "dem/pipeline/runtime/loading_loop.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <stdexcept>

#include "dem/pipeline/runtime/termination.hpp"

namespace dem::pipeline {

StressState stress_state(const dem::System& s) {
  const dem::Mat3 sigma = dem::love_stress(s);
  return {sigma, sigma.trace() / 3.0, -sigma(0, 2)};
}

LoadingLoop::LoadingLoop(StageRun& run, const LoopSettings& settings, std::string series_name,
                         double strain_reference)
    : run_(run),
      recorder_(std::move(series_name)),
      progress_(run.stage),
      settings_(settings),
      strain_reference_(strain_reference),
      mean_diameter_(dem::mean_grain_diameter(run.system.particles)),
      density_(run.system.material.density * run.system.numerics.mass_scale) {}

double LoadingLoop::strain() const {
  return dem::shear_strain(run_.system, strain_reference_);
}

double LoadingLoop::inertial_number(double p) const {
  return dem::inertial_number(dem::current_rates(run_.system).shear, mean_diameter_, density_, p);
}

double LoadingLoop::quasi_static_rate(double p) const {
  return settings_.max_inertial_number / (mean_diameter_ * std::sqrt(density_ / std::max(p, 1e3)));
}

void LoadingLoop::check_quasi_static(double rate, const std::string& rate_key) const {
  // Judged at the consolidation stress p'0: a liquefied state (p' -> 0) cannot be sheared
  // quasi-statically at any finite rate, and its inertial number is recorded in the series.
  double p = run_.carried.p0_pa.value_or(0.0);
  if (!(p > 0.0)) {
    dem::System probe = run_.system;  // forces on a copy: they advance the contact springs
    probe.compute_forces();
    p = stress_state(probe).p;
  }
  const double inertial = dem::inertial_number(rate, mean_diameter_, density_, p);
  if (inertial > settings_.max_inertial_number) {
    char buf[320];
    std::snprintf(buf, sizeof buf,
                  "%s = %g 1/s gives an inertial number %.3g at p'0 = %.4g Pa, above "
                  "numerics.max_inertial_number = %.3g (quasi-static needs a rate <= %.3g 1/s)",
                  rate_key.c_str(), rate, inertial, p, settings_.max_inertial_number,
                  quasi_static_rate(p));
    throw std::invalid_argument(buf);
  }
}

const dem::Measurements& LoadingLoop::sample() {
  const dem::BoundaryRates rates = dem::current_rates(run_.system);
  SampleContext c;
  c.strain_zx = strain();
  c.shear_rate = rates.shear;
  c.inertial_rate = std::max(std::abs(rates.shear), rates.normal.cwiseAbs().maxCoeff());
  c.mean_diameter = mean_diameter_;
  c.inertial_density = density_;
  last_sample_strain_ = c.strain_zx;
  const dem::Measurements& m = recorder_.record(run_.system, c);
  since_sample_ = 0;
  sampled_this_step_ = true;
  return m;
}

void LoadingLoop::check_stability() {
  if (!baseline_) baseline_ = dem::energy_baseline(run_.system);
  if (auto trip = dem::check_stability(run_.system, settings_.limits, *baseline_))
    fail(std::move(*trip));
}

void LoadingLoop::fail(dem::GuardTrip trip) {
  run_.extras.series.push_back(recorder_.series());
  throw GuardTripped(std::move(trip));
}

void LoadingLoop::compute_forces() {
  run_.system.compute_forces();
  sampled_this_step_ = false;
  // Before sampling, so that no sample is taken of a state that has blown up.
  if (!baseline_) baseline_ = dem::energy_baseline(run_.system);
  if (steps_ % settings_.guard_interval == 0) check_stability();
  if (since_sample_ == 0 && steps_ == 0) {
    sample();
  } else if (since_sample_ >= settings_.sample_interval) {
    sample();
  }
}

void LoadingLoop::advance() {
  run_.system.advance();
  ++steps_;
  ++since_sample_;
  ++run_.steps_run;
  throw_if_terminated(run_.system.step);
  if (run_.core_share) run_.core_share->poll();
}

void LoadingLoop::finish() {
  // No force evaluation here: it would advance the incremental contact springs without a
  // step and break restart exactness. Protocols sample at their stopping step instead. The
  // forces are those of the last step, the positions one step on: the check judges exactly
  // the state to be written.
  check_stability();
  report_energy_closure();
  run_.extras.series.push_back(recorder_.series());
}

void LoadingLoop::report_energy_closure() {
  const auto& series = recorder_.series();
  if (series.rows.empty()) return;
  const auto& columns = series.columns;
  const auto at = std::find(columns.begin(), columns.end(), "energy_closure");
  if (at == columns.end()) return;
  const double closure = series.rows.back()[at - columns.begin()];
  // A stage may record several series: keep the worst.
  run_.energy_closure = std::max(std::abs(closure), run_.energy_closure.value_or(0.0));
  const double limit = settings_.energy_closure_warning;
  if (std::abs(closure) > limit)
    std::fprintf(stderr,
                 "[%s] warning: energy balance closes to %.3g of the boundary work (above "
                 "numerics.energy_closure_warning = %.3g): the integration is not accurate at "
                 "these numerics\n",
                 run_.stage.c_str(), closure, limit);
}

double LoadingLoop::controlled_shear_rate(const ShearRateControl& control, double p) const {
  if (!control.inertial) return control.max_rate_per_s;
  // A liquefied specimen (p' -> 0) would otherwise ask for an unbounded slow-down.
  const double p_used = std::max(p, control.floor_pressure_pa);
  const double rate = control.target_inertial / (mean_diameter_ * std::sqrt(density_ / p_used));
  return std::min(rate, control.max_rate_per_s);
}

bool LoadingLoop::adapt_shear_rate(const ShearRateControl& control, int direction) {
  if (!control.inertial || !sampled_this_step_) return false;
  const BoundaryRates now = current_rates(run_.system);
  // Only the shear changes: the normal rates are the stage's own (zero at constant volume).
  set_rates(run_.system,
            BoundaryRates{now.normal, direction * controlled_shear_rate(control, last().p)}, true);
  return true;
}

}  // namespace dem::pipeline
