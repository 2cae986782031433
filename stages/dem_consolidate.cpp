// dem-consolidate: isotropic (re)consolidation to a target mean effective stress by
// strain-rate-controlled boundaries with a stress servo on each axis (physics.md 3.4). The
// walls either hold their shear offset or, with zero_shear_stress, shear until tau_zx = 0,
// which takes a sheared specimen back to an isotropic stress state.
#include <cmath>
#include <cstdio>

#include "dem/pipeline/runtime/loading_loop.hpp"
#include "dem/pipeline/runtime/stress_servo.hpp"

using namespace dem;
using namespace dem::pipeline;

namespace {

std::string section_of(const StageRun& run) {
  return run.arguments.at("section").get<std::string>();
}

void consolidate(StageRun& run) {
  const std::string sec = section_of(run);
  const auto key = [&](const char* k) { return sec + "." + k; };
  System& s = run.system;
  apply_numerics(run);
  const ServoSettings servo = servo_settings(run.config, sec);
  require_reachable_equilibrium(run.config, sec, "material.mu");
  const LoopSettings numerics = loop_settings(run.config);
  std::vector<double> record_pressures = servo.record_pressures_pa;
  nlohmann::json recorded = nlohmann::json::object();

  const double reference = run.carried.strain_reference_m.value_or(shear_displacement(s));
  LoadingLoop loop(run, numerics, sec, reference);
  // The servo reads the stress every few steps: the boundary cannot respond faster anyway.
  const uint64_t servo_interval = 10;
  const double servo_time = servo_interval * s.numerics.dt;
  set_rates(s, BoundaryRates{}, true);  // start from rest, whatever the input was doing
  uint64_t settled_since = 0;
  bool done = false;
  double initial_error = -1.0;
  // The last servo reading, for the report of a servo that runs out of steps: after the last
  // advance() the forces may belong to a rebuilt pair list and say nothing.
  StressState last_stress{Mat3::Zero(), 0.0, 0.0};
  double last_worst = 1.0;
  int last_worst_axis = 0;
  double last_unbalanced = -1.0;  // not measured yet
  while (!done) {
    loop.compute_forces();
    if (loop.steps() % servo_interval == 0) {
      const ServoReading reading =
          servo_control_step(s, loop, servo.p_target_pa, servo.gain, servo_time,
                             servo.max_strain_rate_per_s, servo.zero_shear_stress);
      const StressState& st = reading.stress;
      const double worst = reading.worst_error;
      last_worst_axis = reading.worst_axis;
      if (initial_error < 0) initial_error = worst;
      last_stress = st;
      last_worst = worst;
      for (auto it = record_pressures.begin(); it != record_pressures.end();) {
        if (st.p >= (1.0 - servo.tolerance) * *it) {
          const Measurements m = loop.sample();
          recorded[std::to_string(static_cast<long>(*it))] = {
              {"p", m.p}, {"void_ratio", m.void_ratio}, {"step", s.step}};
          it = record_pressures.erase(it);
        } else {
          ++it;
        }
      }
      settled_since = worst < servo.tolerance ? settled_since + servo_interval : 0;
      if (settled_since >= servo.hold_steps) {
        const Measurements& m = loop.sample();
        last_unbalanced = m.mean_unbalanced_ratio;
        if (m.mean_unbalanced_ratio < servo.unbalanced_ratio) done = true;
      }
      char detail[160];
      std::snprintf(detail, sizeof detail,
                    "p'=%.2f kPa (target %.1f) tau=%.2f kPa worst error %.2f%% (%s)  e=%.4f",
                    st.p / 1e3, servo.p_target_pa / 1e3, st.tau / 1e3, 100 * worst,
                    servo_axis_name(reading.worst_axis), loop.last().void_ratio);
      const double fraction = initial_error > servo.tolerance
                                  ? std::log(initial_error / std::max(worst, servo.tolerance)) /
                                        std::log(initial_error / servo.tolerance)
                                  : 1.0;
      loop.progress().update(
          0.9 * fraction +
              0.1 * std::min(1.0, double(settled_since) / std::max<uint64_t>(servo.hold_steps, 1)),
          detail);
    }
    if (done) set_rates(s, BoundaryRates{}, true);
    loop.advance();
    if (!done && loop.steps() >= servo.max_steps) {
      // A failed servo leaves a state that is no result: the same stop as a guard trip, with
      // a diagnostic file instead of the output.
      GuardTrip trip;
      trip.step = s.step;
      trip.where = sec + " stress servo";
      trip.quantity = "steps without convergence";
      trip.value = static_cast<double>(loop.steps());
      trip.limit = static_cast<double>(servo.max_steps);
      char unbalanced[32] = "not measured";
      if (last_unbalanced >= 0)
        std::snprintf(unbalanced, sizeof unbalanced, "%.3g", last_unbalanced);
      char detail[400];
      std::snprintf(detail, sizeof detail,
                    "%s = %llu reached with p' = %.6g Pa vs target %.6g Pa (sigma_%s = %.6g Pa, "
                    "worst axis error %.3g%% vs %s = %.3g%%; unbalanced ratio %s vs %s = %.3g)",
                    key("max_steps").c_str(), static_cast<unsigned long long>(servo.max_steps),
                    last_stress.p, servo.p_target_pa, servo_axis_name(last_worst_axis),
                    last_worst_axis == 3 ? last_stress.sigma(0, 2)
                                         : last_stress.sigma(last_worst_axis, last_worst_axis),
                    100 * last_worst, key("tolerance").c_str(), 100 * servo.tolerance, unbalanced,
                    key("unbalanced_ratio").c_str(), servo.unbalanced_ratio);
      trip.detail = detail;
      loop.fail(std::move(trip));
    }
  }
  loop.finish();
  const Measurements& m = loop.last();
  run.output_kind = sec == "consolidation" ? "consolidated" : "reconsolidated";
  run.carried.strain_reference_m = shear_displacement(s);
  run.carried.p0_pa = servo.p_target_pa;
  run.carried.void_ratio = m.void_ratio;
  run.carried.recorded_pressures = recorded;
  run.summary = {{"p", m.p},
                 {"void_ratio", m.void_ratio},
                 {"coordination", m.coordination},
                 {"recorded_pressures", recorded}};
}

}  // namespace

int main(int argc, char** argv) {
  StageSpec spec;
  spec.executable = "dem-consolidate";
  spec.protocol = consolidate;
  return stage_main(argc, argv, spec);
}
