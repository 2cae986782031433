// dem-cyclic: constant-volume cyclic simple shear under strain-rate control (walls fixed
// vertically, lateral lengths fixed), in one of two modes (cyclic.control):
//  - "stress": the shear direction reverses when tau reaches +-CSR p'0 (or at
//    +-cyclic.max_strain, the double-amplitude limit, whichever comes first); after the
//    configured number of cycles the last unloading stops at tau = 0, the residual state [a];
//    with cyclic.stop_at_liquefaction it stops at initial liquefaction instead.
//  - "strain": the direction reverses at +-cyclic.strain_amplitude about the start strain; each
//    cycle +gamma_a -> -gamma_a -> +gamma_a after the first quarter is measured (secant
//    modulus, damping ratio, pore pressure ratio) and the stage stops at +gamma_a after the
//    configured number of cycles: the modulus-reduction and damping curves.
// The shear rate is cyclic.strain_rate, or with cyclic.rate_mode "inertial" follows p' (see
// LoadingLoop::adapt_shear_rate).
#include <cmath>
#include <cstdio>

#include "dem/pipeline/runtime/hysteresis_loop.hpp"
#include "dem/pipeline/runtime/loading_loop.hpp"

using namespace dem;
using namespace dem::pipeline;

namespace {

// The number of steps between two checks of the stress in the stress-controlled mode.
constexpr uint64_t check_interval = 10;

// What both modes read, once, at the start: the settings and the state the stage starts from.
struct CyclicStart {
  CyclicSettings section;  // the cyclic section
  LoopSettings numerics;
  double p0;                  // mean stress at the start (Pa)
  double strain_reference_m;  // boundary shear displacement at gamma_zx = 0
};

CyclicStart read_start(const StageRun& run) {
  const CarriedState& carried = run.carried;
  return {cyclic_settings(run.config), loop_settings(run.config),
          carried.p0_pa.value_or(stress_state(run.system).p),
          carried.strain_reference_m.value_or(shear_displacement(run.system))};
}

void report_progress(LoadingLoop& loop, double fraction, int64_t completed, int64_t cycles,
                     double gamma, const StressState& st, int strain_decimals) {
  char detail[200];
  std::snprintf(detail, sizeof detail, "cycle %lld/%lld  gamma=%+.*f%%  p'=%.2f kPa  tau=%+.2f kPa",
                static_cast<long long>(completed), static_cast<long long>(cycles), strain_decimals,
                100 * gamma, st.p / 1e3, st.tau / 1e3);
  loop.progress().update(fraction, detail);
}

// Ends either mode: the last checks, the residual strain and the summary's common keys.
void finish_cyclic(StageRun& run, LoadingLoop& loop, const ShearRateControl& rate,
                   nlohmann::json summary) {
  loop.finish();
  const double residual = loop.strain();
  run.output_kind = "cyclic";
  run.carried.residual_strain = residual;
  summary["residual_strain"] = residual;
  summary["rate_mode"] = rate.inertial ? "inertial" : "fixed";
  summary["p_end"] = loop.last().p;
  run.summary = std::move(summary);
}

void stress_controlled(StageRun& run, const CyclicStart& start) {
  System& s = run.system;
  const CyclicSettings& set = start.section;
  const double p0 = start.p0;
  // The residual-strain end runs until [a] is reached, up to its own cycle limit.
  const int64_t cycles = set.end_on_residual_strain ? set.max_cycles : set.cycles;
  const ShearRateControl& rate = set.rate;
  const double csr = set.csr;
  const double max_strain = set.max_strain;
  const int64_t samples_per_cycle = set.samples_per_cycle;
  const double amplitude = csr * p0;
  // A cycle's path is 4 amplitudes of tau while the specimen is stiff, up to 4 max_strain of
  // gamma once it flows: a sample per share of either resolves both (paper Figs. 3-6). The
  // shares are a third of the path per samples_per_cycle, not a quarter, so that the checks
  // every 10 steps, which overshoot a share, still leave at least samples_per_cycle.
  const double tau_per_sample =
      samples_per_cycle > 0 ? 3 * amplitude / samples_per_cycle : HUGE_VAL;
  const double strain_per_sample =
      samples_per_cycle > 0 ? 3 * max_strain / samples_per_cycle : HUGE_VAL;
  LoadingLoop loop(run, start.numerics, "cyclic", start.strain_reference_m);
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
  // The residual-strain end: armed by a reversal at -tau_amp after initial liquefaction, it
  // reads the strain where tau next returns to 0.
  bool watching_zero = false;
  std::string end = set.end_on_residual_strain ? "max_cycles" : "cycles";
  // The inertial mode sets its first rate from the first sample, after the first forces.
  if (!rate.inertial)
    set_rates(s, BoundaryRates{Vec3::Zero(), direction * rate.max_rate_per_s}, true);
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
      if (set.stop_at_liquefaction && liquefaction_cycle >= 0) {
        // Where a study needs only the cycles to liquefaction, the rest would be wasted time.
        stopped_at_liquefaction = true;
        end = "liquefaction";
        loop.sample();
        set_rates(s, BoundaryRates{}, true);
        done = true;
      } else if (watching_zero && st.tau >= 0.0) {
        watching_zero = false;
        if (gamma <= set.end_strain) {
          end = "residual_strain";
          loop.sample();
          set_rates(s, BoundaryRates{}, true);
          done = true;
        }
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
        watching_zero =
            set.end_on_residual_strain && direction < 0 && !strain_limit && liquefaction_cycle >= 0;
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
      report_progress(loop, (completed + 0.5 * (half_cycles % 2)) / double(cycles), completed,
                      cycles, gamma, st, 3);
    }
    loop.advance();
  }
  if (end == "max_cycles")
    std::fprintf(stderr,
                 "[cyclic] warning: cyclic.end 'residual_strain': no tau = 0 after a reversal at "
                 "-tau_amp reached gamma <= cyclic.end_strain = %g within cyclic.max_cycles = "
                 "%lld cycles; the stage ended at tau = 0 after them (summary end 'max_cycles')\n",
                 set.end_strain, static_cast<long long>(cycles));
  nlohmann::json summary = {{"control", "stress"},
                            {"end", end},
                            {"cycles", completed},
                            {"half_cycles_to_initial_liquefaction", liquefaction_cycle},
                            {"double_amplitude_strain", gamma_max - gamma_min},
                            {"reversals", reversals},
                            {"strain_limited_half_cycles", strain_limited},
                            {"final_unloading_stopped_at_strain_limit", stopped_at_strain_limit},
                            {"stopped_at_liquefaction", stopped_at_liquefaction}};
  if (set.end_on_residual_strain) summary["end_strain_target"] = set.end_strain;
  finish_cyclic(run, loop, rate, std::move(summary));
}

nlohmann::json loop_record(int64_t cycle, const LoopMeasures& m, double p, double p0) {
  return {{"cycle", cycle},
          {"strain_amplitude", 0.5 * (m.strain_max - m.strain_min)},
          {"G_Pa", m.secant_modulus_pa},
          {"damping_ratio", m.damping_ratio},
          {"dissipated_work_J_per_m3", m.dissipated_work_j_per_m3},
          {"tau_drift_Pa", m.tau_drift_pa},
          {"pore_pressure_ratio", 1.0 - p / p0},
          {"p_end_Pa", p},
          {"tau_min_Pa", m.tau_min},
          {"tau_max_Pa", m.tau_max},
          {"strain_min", m.strain_min},
          {"strain_max", m.strain_max},
          {"loop_points", m.points}};
}

void strain_controlled(StageRun& run, const CyclicStart& start) {
  System& s = run.system;
  const CyclicSettings& set = start.section;
  const double p0 = start.p0;
  const int64_t cycles = set.cycles;
  const ShearRateControl& rate = set.rate;
  const double amplitude = set.strain_amplitude;
  // A cycle's path is 4 amplitudes of gamma; a third of it per share, as in the stress mode.
  const double strain_per_sample =
      set.samples_per_cycle > 0 ? 3 * amplitude / set.samples_per_cycle : HUGE_VAL;
  LoadingLoop loop(run, start.numerics, "cyclic", start.strain_reference_m);
  if (!rate.inertial) loop.check_quasi_static(rate.max_rate_per_s, "cyclic.strain_rate");
  const double center = loop.strain();

  int direction = +1;
  int64_t completed = 0;
  int64_t half_cycles = 0;
  int64_t liquefaction_cycle = -1;
  bool in_cycles = false;  // past the first quarter, the virgin loading to +gamma_a
  HysteresisLoop hysteresis;
  nlohmann::json loops = nlohmann::json::array();
  nlohmann::json reversals = nlohmann::json::array();
  bool stopped_at_liquefaction = false;
  if (!rate.inertial)
    set_rates(s, BoundaryRates{Vec3::Zero(), direction * rate.max_rate_per_s}, true);
  bool done = false;
  while (!done) {
    loop.compute_forces();
    loop.adapt_shear_rate(rate, direction);
    const double gamma = loop.strain();
    // The strain is checked every step, so that each loop turns at the amplitude itself
    // (within one step's strain increment) however small the amplitude is.
    const bool reverse = direction * (gamma - center) >= amplitude;
    if (reverse || loop.steps() % check_interval == 0) {
      const StressState st = stress_state(s);
      if (in_cycles) hysteresis.add(s.time, gamma, st.tau);
      if (liquefaction_cycle < 0 && st.p < 0.05 * p0) liquefaction_cycle = half_cycles;
      if (set.stop_at_liquefaction && liquefaction_cycle >= 0) {
        stopped_at_liquefaction = true;
        loop.sample();
        set_rates(s, BoundaryRates{}, true);
        done = true;
      } else if (reverse) {
        ++half_cycles;
        reversals.push_back({{"step", s.step}, {"strain", gamma}, {"tau", st.tau}, {"p", st.p}});
        loop.sample();
        if (direction > 0) {
          if (in_cycles) {
            loops.push_back(loop_record(completed + 1, hysteresis.close(), st.p, p0));
            ++completed;
          } else {
            in_cycles = true;
            hysteresis.add(s.time, gamma, st.tau);
          }
        }
        if (completed >= cycles) {
          set_rates(s, BoundaryRates{}, true);
          done = true;
        } else {
          direction = -direction;
          const double new_rate = loop.controlled_shear_rate(rate, loop.last().p);
          set_rates(s, BoundaryRates{Vec3::Zero(), direction * new_rate}, true);
        }
      }
      if (!loop.sampled_this_step() &&
          std::abs(gamma - loop.last_sample_strain()) >= strain_per_sample)
        loop.sample();
      if (loop.steps() % check_interval == 0) {
        // Quarter, then half-cycles of a half each: the fraction of the path done.
        const double path = in_cycles ? 0.25 + 0.5 * (half_cycles - 1) : 0.0;
        report_progress(loop, std::min(1.0, path / (2.0 * cycles + 0.25)), completed, cycles, gamma,
                        st, 4);
      }
    }
    loop.advance();
  }
  finish_cyclic(run, loop, rate,
                {{"control", "strain"},
                 {"strain_amplitude", amplitude},
                 {"cycles", completed},
                 {"loops", loops},
                 {"half_cycles_to_initial_liquefaction", liquefaction_cycle},
                 {"reversals", reversals},
                 {"stopped_at_liquefaction", stopped_at_liquefaction}});
}

void cyclic(StageRun& run) {
  apply_numerics(run);
  const CyclicStart start = read_start(run);
  if (start.section.strain_control)
    strain_controlled(run, start);
  else
    stress_controlled(run, start);
}

}  // namespace

int main(int argc, char** argv) {
  StageSpec spec;
  spec.executable = "dem-cyclic";
  spec.protocol = cyclic;
  return stage_main(argc, argv, spec);
}
