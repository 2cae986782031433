// dem-cyclic: constant-volume cyclic simple shear under strain-rate control (walls fixed
// vertically, lateral lengths fixed). The shear direction reverses when tau reaches
// +-CSR p'0 (or at +-cyclic.max_strain, the double-amplitude limit, whichever comes first);
// after the configured number of cycles the last unloading stops at tau = 0, the residual
// state [a]; with cyclic.stop_at_liquefaction it stops at initial liquefaction instead. The
// shear rate is cyclic.strain_rate, or with cyclic.rate_mode "inertial" follows p' (see
// LoadingLoop::adapt_shear_rate).
#include <cmath>
#include <cstdio>

#include "dem/pipeline/config.hpp"
#include "dem/pipeline/loading_loop.hpp"

using namespace dem;
using namespace dem::pipeline;

namespace {

void cyclic(StageRun& run) {
  System& s = run.system;
  apply_numerics(run);
  const nlohmann::json ctl = run.extras.controller;
  const double p0 = ctl.value("p0", stress_state(s).p);
  const double csr = number_at(run.config, "cyclic.csr");
  const int64_t cycles = integer_at(run.config, "cyclic.cycles");
  const ShearRateControl rate = shear_rate_control(run.config, "cyclic");
  const bool stop_at_liquefaction = flag_at(run.config, "cyclic.stop_at_liquefaction");
  const double max_strain = number_at(run.config, "cyclic.max_strain");
  const int64_t samples_per_cycle = integer_at(run.config, "cyclic.samples_per_cycle");
  const double amplitude = csr * p0;
  // A cycle's path is 4 amplitudes of tau while the specimen is stiff, up to 4 max_strain of
  // gamma once it flows: a sample per share of either resolves both (paper Figs. 3-6). The
  // shares are a third of the path per samples_per_cycle, not a quarter, so that the checks
  // every 10 steps, which overshoot a share, still leave at least samples_per_cycle.
  const double tau_per_sample =
      samples_per_cycle > 0 ? 3 * amplitude / samples_per_cycle : HUGE_VAL;
  const double strain_per_sample =
      samples_per_cycle > 0 ? 3 * max_strain / samples_per_cycle : HUGE_VAL;
  const double reference = ctl.value("strain_reference_m", shear_displacement(s));
  LoadingLoop loop(run, "cyclic", reference);
  // The inertial mode's target is checked against the limit with the configuration.
  if (!rate.inertial) loop.check_quasi_static(rate.max_rate_per_s, "cyclic.strain_rate");

  int direction = +1;     // first loading towards positive gamma
  int64_t completed = 0;  // full cycles: +amp, -amp, back to loading positive
  bool unloading_to_zero = false;
  int64_t liquefaction_cycle = -1;  // first half-cycle with p' < 0.05 p'0
  double gamma_min = 0, gamma_max = 0;
  int64_t half_cycles = 0;
  nlohmann::json reversals = nlohmann::json::array();
  int64_t strain_limited = 0;  // half-cycles ended by cyclic.max_strain
  bool stopped_at_strain_limit = false;
  bool stopped_at_liquefaction = false;
  // The inertial mode sets its first rate from the first sample, after the first forces.
  if (!rate.inertial)
    set_rates(s, BoundaryRates{Vec3::Zero(), direction * rate.max_rate_per_s}, true);
  const uint64_t check_interval = 10;
  bool done = false;
  while (!done) {
    loop.compute_forces();
    loop.adapt_shear_rate(rate, direction);
    if (loop.steps() % check_interval == 0) {
      const StressState st = stress_state(s);
      const double gamma = loop.strain();
      gamma_min = std::min(gamma_min, gamma);
      gamma_max = std::max(gamma_max, gamma);
      if (liquefaction_cycle < 0 && st.p < 0.05 * p0) liquefaction_cycle = half_cycles;
      // A liquefied specimen may flow far before tau recovers: like the double-amplitude limit
      // of a laboratory test, cyclic.max_strain ends a half-cycle as the amplitude would.
      const bool strain_limit = gamma * direction >= max_strain;
      if (stop_at_liquefaction && liquefaction_cycle >= 0) {
        // Where a study needs only the cycles to liquefaction, the rest would be wasted time.
        stopped_at_liquefaction = true;
        loop.sample();
        set_rates(s, BoundaryRates{}, true);
        done = true;
      } else if (unloading_to_zero) {
        if (st.tau >= 0.0 || strain_limit) {
          if (strain_limit) stopped_at_strain_limit = true;
          loop.sample();
          set_rates(s, BoundaryRates{}, true);
          done = true;
        }
      } else if (direction * st.tau >= amplitude || strain_limit) {
        // A reversal from negative loading completes a cycle.
        if (direction < 0) ++completed;
        ++half_cycles;
        strain_limited += strain_limit;
        reversals.push_back({{"step", s.step},
                             {"strain", gamma},
                             {"tau", st.tau},
                             {"p", st.p},
                             {"strain_limited", strain_limit}});
        loop.sample();
        direction = -direction;
        if (completed >= cycles) unloading_to_zero = true;
        const double new_rate = loop.controlled_shear_rate(rate, loop.last().p);
        set_rates(s, BoundaryRates{Vec3::Zero(), direction * new_rate}, true);
      }
      // Sampling measures and never changes the state, so the extra samples keep every bit;
      // a step that reversed or stopped has its sample already.
      if (!loop.sampled_this_step() &&
          (std::abs(st.tau - loop.last().tau) >= tau_per_sample ||
           std::abs(gamma - loop.last_sample_strain()) >= strain_per_sample))
        loop.sample();
      char detail[200];
      std::snprintf(detail, sizeof detail,
                    "cycle %lld/%lld  gamma=%+.3f%%  p'=%.2f kPa  tau=%+.2f kPa",
                    static_cast<long long>(completed), static_cast<long long>(cycles), 100 * gamma,
                    st.p / 1e3, st.tau / 1e3);
      loop.progress().update((completed + 0.5 * (half_cycles % 2)) / double(cycles), detail);
    }
    loop.advance();
  }
  loop.finish();
  const double residual = loop.strain();
  run.output_kind = "cyclic";
  run.extras.controller["residual_strain"] = residual;
  run.summary = {{"residual_strain", residual},
                 {"cycles", completed},
                 {"half_cycles_to_initial_liquefaction", liquefaction_cycle},
                 {"double_amplitude_strain", gamma_max - gamma_min},
                 {"reversals", reversals},
                 {"strain_limited_half_cycles", strain_limited},
                 {"final_unloading_stopped_at_strain_limit", stopped_at_strain_limit},
                 {"stopped_at_liquefaction", stopped_at_liquefaction},
                 {"rate_mode", rate.inertial ? "inertial" : "fixed"},
                 {"p_end", loop.last().p}};
}

}  // namespace

int main(int argc, char** argv) {
  StageSpec spec;
  spec.executable = "dem-cyclic";
  spec.stage = "cyclic";
  spec.description = "constant-volume cyclic simple shear to the residual state after N cycles";
  spec.accepted_kinds = {"consolidated", "reconsolidated"};
  spec.protocol = cyclic;
  return stage_main(argc, argv, spec);
}
