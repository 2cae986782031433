// dem-shear: constant-volume simple shear, either on to a target strain of the cyclic
// stage's convention (--to-strain G, the branches [b]-[e]), over a strain G towards the other
// side of zero (--travel G: the recovery check's one-way shear of a liquefied state), or
// monotonically from the start of the stage to +-monotonic.max_strain (--monotonic + or -).
// The rate follows the section's rate_mode (monotonic, or cyclic for the branches, at the
// cyclic stage's rate after initial liquefaction): fixed, or set from p' at every sample.
#include <cmath>
#include <cstdio>

#include "dem/pipeline/runtime/loading_loop.hpp"

using namespace dem;
using namespace dem::pipeline;

namespace {

void shear(StageRun& run) {
  System& s = run.system;
  apply_numerics(run);
  const LoopSettings numerics = loop_settings(run.config);
  const MonotonicSettings monotonic_section = monotonic_settings(run.config);
  const CyclicSettings cyclic_section = cyclic_settings(run.config);
  const bool monotonic = run.arguments.contains("monotonic");
  double reference, target;
  std::string series_name;
  // The branches (--to-strain, --travel) shear the liquefied [a] on, so they shear as the
  // cyclic stage does after initial liquefaction.
  const std::string rate_key =
      monotonic ? "monotonic.strain_rate"
                : (cyclic_section.liquefied_rate_set ? "cyclic.liquefied_strain_rate"
                                                     : "cyclic.strain_rate");
  const ShearRateControl rate = monotonic ? monotonic_section.rate : cyclic_section.liquefied_rate;
  if (monotonic) {
    const std::string sign = run.arguments["monotonic"];
    reference = shear_displacement(s);  // strain counted from the start of the stage
    target = (sign == "+" ? 1.0 : -1.0) * monotonic_section.max_strain;
    series_name = std::string("monotonic_") + (sign == "+" ? "pos" : "neg");
  } else {
    reference = run.carried.strain_reference_m.value_or(shear_displacement(s));
    if (run.arguments.contains("travel")) {
      // Away from the side the state is on: a liquefied state sheared on until it recovers.
      const double now = shear_strain(s, reference);
      const double travel = run.arguments["travel"].get<double>();
      target = now <= 0.0 ? now + travel : now - travel;
    } else {
      target = run.arguments["to_strain"].get<double>();
    }
    series_name = "shear_to_" + std::to_string(target);
  }
  LoadingLoop loop(run, numerics, series_name, reference);
  // The inertial mode's target is checked against the limit with the configuration.
  if (!rate.inertial) loop.check_quasi_static(rate.max_rate_per_s, rate_key);
  const double start = loop.strain();
  const int direction = target >= start ? +1 : -1;
  // The inertial mode sets its first rate from the first sample, after the first forces.
  if (!rate.inertial)
    set_rates(s, BoundaryRates{Vec3::Zero(), direction * rate.max_rate_per_s}, true);
  bool done = std::abs(target - start) == 0.0;
  while (!done) {
    loop.compute_forces();
    loop.adapt_shear_rate(rate, direction);
    const double gamma = loop.strain();
    if ((target - gamma) * direction <= 0.0) {
      loop.sample();
      set_rates(s, BoundaryRates{}, true);
      done = true;
    } else if (loop.steps() % 100 == 0) {
      const StressState st = stress_state(s);
      char detail[160];
      std::snprintf(detail, sizeof detail, "gamma=%+.3f%% (to %+.2f%%)  p'=%.2f kPa  tau=%+.2f kPa",
                    100 * gamma, 100 * target, st.p / 1e3, st.tau / 1e3);
      loop.progress().update((gamma - start) / (target - start), detail);
    }
    loop.advance();
  }
  loop.finish();
  run.output_kind = monotonic ? "monotonic" : "sheared";
  // A monotonic shear keeps the residual strain of the state it started from.
  if (!monotonic)
    run.carried.residual_strain = loop.strain();
  else if (!run.carried.residual_strain)
    run.carried.residual_strain = 0.0;
  run.summary = {{"strain_start", start},
                 {"strain_end", loop.strain()},
                 {"p_end", loop.last().p},
                 {"tau_end", loop.last().tau},
                 {"rate_mode", rate.inertial ? "inertial" : "fixed"}};
}

}  // namespace

int main(int argc, char** argv) {
  StageSpec spec;
  spec.executable = "dem-shear";
  spec.protocol = shear;
  return stage_main(argc, argv, spec);
}
