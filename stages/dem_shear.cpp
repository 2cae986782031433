// dem-shear: constant-volume simple shear, either on to a target strain of the cyclic
// stage's convention (--to-strain G, the branches [b]-[e]), over a strain G towards the other
// side of zero (--travel G: the recovery check's one-way shear of a liquefied state), or
// monotonically from the start of the stage to +-monotonic.max_strain (--monotonic + or -).
// The rate follows the section's rate_mode (monotonic, or cyclic for the branches): fixed, or
// set from p' at every sample.
#include <cmath>
#include <cstdio>

#include "dem/pipeline/loading_loop.hpp"

using namespace dem;
using namespace dem::pipeline;

namespace {

void shear(StageRun& run) {
  System& s = run.system;
  apply_numerics(run);
  const LoopSettings numerics = loop_settings(run.config);
  const MonotonicSettings monotonic_section = monotonic_settings(run.config);
  const CyclicSettings cyclic_section = cyclic_settings(run.config);
  const nlohmann::json ctl = run.extras.controller;
  const bool monotonic = run.arguments.contains("monotonic");
  double reference, target;
  std::string series_name;
  // The branches (--to-strain) continue the cyclic loading, so they shear as it does.
  const std::string section = monotonic ? "monotonic" : "cyclic";
  const ShearRateControl rate = monotonic ? monotonic_section.rate : cyclic_section.rate;
  if (monotonic) {
    const std::string sign = run.arguments["monotonic"];
    reference = shear_displacement(s);  // strain counted from the start of the stage
    target = (sign == "+" ? 1.0 : -1.0) * monotonic_section.max_strain;
    series_name = std::string("monotonic_") + (sign == "+" ? "pos" : "neg");
  } else {
    reference = ctl.value("strain_reference_m", shear_displacement(s));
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
  if (!rate.inertial) loop.check_quasi_static(rate.max_rate_per_s, section + ".strain_rate");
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
  run.extras.controller["residual_strain"] =
      monotonic ? ctl.value("residual_strain", 0.0) : loop.strain();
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
  spec.stage = "shear";
  spec.description = "constant-volume shear to a target strain or monotonic to +-max_strain";
  spec.accepted_kinds = {"consolidated", "reconsolidated", "cyclic", "sheared"};
  spec.add_options = [](CLI::App& app) {
    auto to_strain = std::make_shared<double>(0.0);
    auto travel = std::make_shared<double>(0.0);
    auto monotonic = std::make_shared<std::string>();
    auto* t =
        app.add_option("--to-strain", *to_strain, "target gamma_zx as a fraction (-0.03 is -3 %)");
    auto* v = app.add_option("--travel", *travel,
                             "strain to shear over towards the other side of zero, as a fraction "
                             "(from gamma to gamma + G when gamma <= 0, else to gamma - G)");
    auto* m = app.add_option("--monotonic", *monotonic, "monotonic shear direction: + or -")
                  ->check(CLI::IsMember({"+", "-"}));
    t->excludes(m)->excludes(v);
    v->excludes(m)->excludes(t);
    m->excludes(t)->excludes(v);
    return std::function<nlohmann::json()>([to_strain, travel, monotonic, t, v] {
      if (t->count() > 0) return nlohmann::json{{"to_strain", *to_strain}};
      if (v->count() > 0) return nlohmann::json{{"travel", *travel}};
      if (!monotonic->empty()) return nlohmann::json{{"monotonic", *monotonic}};
      return nlohmann::json::object();
    });
  };
  spec.validate = [](const StageRun& run) {
    if (run.arguments.empty())
      throw std::invalid_argument("give --to-strain G, --travel G or --monotonic +|-");
    const std::string& kind = run.input->extras.kind;
    const bool monotonic = run.arguments.contains("monotonic");
    if (monotonic && kind != "consolidated" && kind != "reconsolidated")
      throw std::invalid_argument(
          "--monotonic needs a consolidated or reconsolidated state, got '" + kind + "'");
    const std::string option = run.arguments.contains("travel") ? "--travel" : "--to-strain";
    if (!monotonic && kind != "cyclic" && kind != "sheared")
      throw std::invalid_argument(option + " continues a cyclic or sheared state, got '" + kind +
                                  "'");
    if (run.arguments.contains("to_strain") &&
        !std::isfinite(run.arguments["to_strain"].get<double>()))
      throw std::invalid_argument("--to-strain must be a finite fraction");
    if (run.arguments.contains("travel")) {
      const double travel = run.arguments["travel"].get<double>();
      if (!(travel > 0.0 && travel <= 1.0))
        throw std::invalid_argument("--travel must be a strain in (0, 1], got " +
                                    std::to_string(travel));
    }
  };
  spec.protocol = shear;
  return stage_main(argc, argv, spec);
}
