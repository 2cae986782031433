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
// The shear rate is cyclic.strain_rate, from initial liquefaction on
// cyclic.liquefied_strain_rate where that is set, or with cyclic.rate_mode "inertial" follows
// p' under that cap (see LoadingLoop::adapt_shear_rate).
#include <cmath>
#include <cstdio>

#include "dem/pipeline/runtime/hysteresis_loop.hpp"
#include "dem/pipeline/runtime/loading_loop.hpp"

using namespace dem;
using namespace dem::pipeline;

namespace {

// The number of steps between two checks of the stress (the strain mode checks, besides, at
// the step its strain reaches the amplitude).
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

// What a control does at a check: go on, reverse the shear, or stop the stage.
enum class Turn { go_on, reverse, stop };

// One mode of the stage: when it looks at the specimen, and what it does with what it sees.
// The loop both modes share (run_cycles) drives the boundary, finds initial liquefaction,
// records and makes each reversal, samples and ends the stage.
class CyclicControl {
 public:
  virtual ~CyclicControl() = default;
  // Whether to look at the stress this step.
  virtual bool check_due(uint64_t steps, double gamma, int direction) const = 0;
  // What the mode keeps of every check, before anything is decided.
  virtual void observe(double time, double gamma, const StressState& st) = 0;
  virtual Turn decide(const StressState& st, double gamma, int direction,
                      int64_t liquefaction_cycle) = 0;
  // At a reversal from `direction`: the mode's own fields of its record and its counts.
  // Returns true where the stage ends at this reversal instead of turning.
  virtual bool on_reversal(nlohmann::json& record, const StressState& st, double gamma,
                           int direction, int64_t liquefaction_cycle) = 0;
  // Whether the path since the last sample is worth a sample of its own.
  virtual bool sample_due(const LoadingLoop& loop, const StressState& st, double gamma) const = 0;
  virtual void report(LoadingLoop& loop, uint64_t steps, double gamma, const StressState& st,
                      int64_t half_cycles) const = 0;
};

// What the shared loop records, for the summary.
struct CycleRecord {
  int64_t half_cycles = 0;
  int64_t liquefaction_cycle = -1;  // first half-cycle with p' < 0.05 p'0
  nlohmann::json reversals = nlohmann::json::array();
  bool stopped_at_liquefaction = false;
  int64_t liquefied_rate_step = -1;  // the step cyclic.liquefied_strain_rate took over
};

// The shear at the rate of `rate`, reversed and ended as `control` says, until it stops.
CycleRecord run_cycles(StageRun& run, LoadingLoop& loop, const CyclicSettings& set, double p0,
                       CyclicControl& control) {
  System& s = run.system;
  // The rate before initial liquefaction; from it on, the liquefied rate.
  const ShearRateControl* rate = &set.rate;
  // The inertial mode's target is checked against the limit with the configuration.
  if (!rate->inertial) {
    loop.check_quasi_static(rate->max_rate_per_s, "cyclic.strain_rate");
    if (set.liquefied_rate_set)
      loop.check_quasi_static(set.liquefied_rate.max_rate_per_s, "cyclic.liquefied_strain_rate");
  }
  CycleRecord record;
  int direction = +1;  // first loading towards positive gamma
  // The inertial mode sets its first rate from the first sample, after the first forces.
  if (!rate->inertial)
    set_rates(s, BoundaryRates{Vec3::Zero(), direction * rate->max_rate_per_s}, true);
  bool done = false;
  auto stop = [&] {
    set_rates(s, BoundaryRates{}, true);
    done = true;
  };
  while (!done) {
    loop.compute_forces();
    loop.adapt_shear_rate(*rate, direction);
    const double gamma = loop.strain();
    if (control.check_due(loop.steps(), gamma, direction)) {
      const StressState st = stress_state(s);
      control.observe(s.time, gamma, st);
      if (record.liquefaction_cycle < 0 && st.p < 0.05 * p0) {
        record.liquefaction_cycle = record.half_cycles;
        if (set.liquefied_rate_set && !set.stop_at_liquefaction) {
          const bool changes = set.liquefied_rate.max_rate_per_s != rate->max_rate_per_s;
          rate = &set.liquefied_rate;
          record.liquefied_rate_step = static_cast<int64_t>(s.step);
          // The inertial mode sets its rate at its next sample. The same rate is left alone:
          // the affine kick of a zero change reads the walls' rate back with round-off.
          if (!rate->inertial && changes)
            set_rates(s, BoundaryRates{Vec3::Zero(), direction * rate->max_rate_per_s}, true);
        }
      }
      if (set.stop_at_liquefaction && record.liquefaction_cycle >= 0) {
        // Where a study needs only the cycles to liquefaction, the rest would be wasted time.
        record.stopped_at_liquefaction = true;
        loop.sample();
        stop();
      } else {
        switch (control.decide(st, gamma, direction, record.liquefaction_cycle)) {
          case Turn::go_on:
            break;
          case Turn::stop:
            loop.sample();
            stop();
            break;
          case Turn::reverse: {
            ++record.half_cycles;
            nlohmann::json reversal = {
                {"step", s.step}, {"strain", gamma}, {"tau", st.tau}, {"p", st.p}};
            const bool ends =
                control.on_reversal(reversal, st, gamma, direction, record.liquefaction_cycle);
            record.reversals.push_back(std::move(reversal));
            loop.sample();
            if (ends) {
              stop();
            } else {
              direction = -direction;
              const double new_rate = loop.controlled_shear_rate(*rate, loop.last().p);
              set_rates(s, BoundaryRates{Vec3::Zero(), direction * new_rate}, true);
            }
            break;
          }
        }
      }
      // Sampling measures and never changes the state, so the extra samples keep every bit;
      // a step that reversed or stopped has its sample already.
      if (!loop.sampled_this_step() && control.sample_due(loop, st, gamma)) loop.sample();
      control.report(loop, loop.steps(), gamma, st, record.half_cycles);
    }
    loop.advance();
  }
  return record;
}

// Where cyclic.liquefied_strain_rate is set: the rate and the step it took over (-1: the
// specimen never liquefied, or the stage stopped there).
void add_liquefied_rate(nlohmann::json& summary, const CyclicSettings& set,
                        const CycleRecord& record) {
  if (!set.liquefied_rate_set) return;
  summary["liquefied_strain_rate"] = set.liquefied_rate.max_rate_per_s;
  summary["liquefied_rate_step"] = record.liquefied_rate_step;
}

// The stress mode: reversals at +-CSR p'0 or at +-cyclic.max_strain, the last unloading to
// tau = 0 after the cycles (or, with the residual-strain end, at the first tau = 0 after a
// reversal at -tau_amp past initial liquefaction with gamma at or beyond cyclic.end_strain).
class StressControl final : public CyclicControl {
 public:
  StressControl(const CyclicSettings& set, double p0)
      : set_(set),
        cycles_(set.end_on_residual_strain ? set.max_cycles : set.cycles),
        amplitude_(set.csr * p0),
        // A cycle's path is 4 amplitudes of tau while the specimen is stiff, up to 4
        // max_strain of gamma once it flows: a sample per share of either resolves both (paper
        // Figs. 3-6). The shares are a third of the path per samples_per_cycle, not a quarter,
        // so that the checks every 10 steps, which overshoot a share, still leave at least
        // samples_per_cycle.
        tau_per_sample_(set.samples_per_cycle > 0 ? 3 * amplitude_ / set.samples_per_cycle
                                                  : HUGE_VAL),
        strain_per_sample_(set.samples_per_cycle > 0 ? 3 * set.max_strain / set.samples_per_cycle
                                                     : HUGE_VAL),
        end_(set.end_on_residual_strain ? "max_cycles" : "cycles") {}

  bool check_due(uint64_t steps, double, int) const override { return steps % check_interval == 0; }
  void observe(double, double gamma, const StressState&) override {
    gamma_min_ = std::min(gamma_min_, gamma);
    gamma_max_ = std::max(gamma_max_, gamma);
  }
  Turn decide(const StressState& st, double gamma, int direction, int64_t) override {
    // A liquefied specimen may flow far before tau recovers: like the double-amplitude limit
    // of a laboratory test, cyclic.max_strain ends a half-cycle as the amplitude would.
    strain_limit_ = gamma * direction >= set_.max_strain;
    if (watching_zero_ && st.tau >= 0.0) {
      watching_zero_ = false;
      if (gamma > set_.end_strain) return Turn::go_on;
      end_ = "residual_strain";
      return Turn::stop;
    }
    if (unloading_to_zero_) {
      if (!(st.tau >= 0.0 || strain_limit_)) return Turn::go_on;
      if (strain_limit_) stopped_at_strain_limit_ = true;
      return Turn::stop;
    }
    return direction * st.tau >= amplitude_ || strain_limit_ ? Turn::reverse : Turn::go_on;
  }
  bool on_reversal(nlohmann::json& record, const StressState&, double, int direction,
                   int64_t liquefaction_cycle) override {
    // A reversal from negative loading completes a cycle.
    if (direction < 0) ++completed_;
    strain_limited_ += strain_limit_;
    record["strain_limited"] = strain_limit_;
    // The residual-strain end: armed by a reversal at -tau_amp after initial liquefaction, it
    // reads the strain where tau next returns to 0.
    watching_zero_ =
        set_.end_on_residual_strain && direction < 0 && !strain_limit_ && liquefaction_cycle >= 0;
    if (completed_ >= cycles_) unloading_to_zero_ = true;
    return false;
  }
  bool sample_due(const LoadingLoop& loop, const StressState& st, double gamma) const override {
    return std::abs(st.tau - loop.last().tau) >= tau_per_sample_ ||
           std::abs(gamma - loop.last_sample_strain()) >= strain_per_sample_;
  }
  void report(LoadingLoop& loop, uint64_t, double gamma, const StressState& st,
              int64_t half_cycles) const override {
    report_progress(loop, (completed_ + 0.5 * (half_cycles % 2)) / double(cycles_), completed_,
                    cycles_, gamma, st, 3);
  }

  nlohmann::json summary(const CycleRecord& record) const {
    if (end_ == "max_cycles" && !record.stopped_at_liquefaction)
      std::fprintf(stderr,
                   "[cyclic] warning: cyclic.end 'residual_strain': no tau = 0 after a reversal at "
                   "-tau_amp reached gamma <= cyclic.end_strain = %g within cyclic.max_cycles = "
                   "%lld cycles; the stage ended at tau = 0 after them (summary end "
                   "'max_cycles')\n",
                   set_.end_strain, static_cast<long long>(cycles_));
    nlohmann::json summary = {
        {"control", "stress"},
        {"end", record.stopped_at_liquefaction ? std::string("liquefaction") : end_},
        {"cycles", completed_},
        {"half_cycles_to_initial_liquefaction", record.liquefaction_cycle},
        {"double_amplitude_strain", gamma_max_ - gamma_min_},
        {"reversals", record.reversals},
        {"strain_limited_half_cycles", strain_limited_},
        {"final_unloading_stopped_at_strain_limit", stopped_at_strain_limit_},
        {"stopped_at_liquefaction", record.stopped_at_liquefaction}};
    if (set_.end_on_residual_strain) summary["end_strain_target"] = set_.end_strain;
    return summary;
  }

 private:
  const CyclicSettings& set_;
  const int64_t cycles_;  // the residual-strain end runs up to its own cycle limit
  const double amplitude_, tau_per_sample_, strain_per_sample_;
  std::string end_;
  int64_t completed_ = 0;       // full cycles: +amp, -amp, back to loading positive
  int64_t strain_limited_ = 0;  // half-cycles ended by cyclic.max_strain
  double gamma_min_ = 0, gamma_max_ = 0;
  bool strain_limit_ = false;  // at the last check
  bool unloading_to_zero_ = false, watching_zero_ = false, stopped_at_strain_limit_ = false;
};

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

// The strain mode: reversals at +-cyclic.strain_amplitude about the start strain, each loop
// after the first quarter measured, the stage ending at +gamma_a after the cycles.
class StrainControl final : public CyclicControl {
 public:
  StrainControl(const CyclicSettings& set, double p0, double center)
      : cycles_(set.cycles),
        amplitude_(set.strain_amplitude),
        p0_(p0),
        center_(center),
        // A cycle's path is 4 amplitudes of gamma; a third of it per share, as in the stress
        // mode.
        strain_per_sample_(set.samples_per_cycle > 0 ? 3 * amplitude_ / set.samples_per_cycle
                                                     : HUGE_VAL) {}

  // The strain is checked every step, so that each loop turns at the amplitude itself
  // (within one step's strain increment) however small the amplitude is.
  bool check_due(uint64_t steps, double gamma, int direction) const override {
    return reaches_amplitude(gamma, direction) || steps % check_interval == 0;
  }
  void observe(double time, double gamma, const StressState& st) override {
    time_ = time;
    if (in_cycles_) hysteresis_.add(time, gamma, st.tau);
  }
  Turn decide(const StressState&, double gamma, int direction, int64_t) override {
    return reaches_amplitude(gamma, direction) ? Turn::reverse : Turn::go_on;
  }
  bool on_reversal(nlohmann::json&, const StressState& st, double gamma, int direction,
                   int64_t) override {
    if (direction > 0) {
      if (in_cycles_) {
        loops_.push_back(loop_record(completed_ + 1, hysteresis_.close(), st.p, p0_));
        ++completed_;
      } else {
        in_cycles_ = true;
        hysteresis_.add(time_, gamma, st.tau);
      }
    }
    return completed_ >= cycles_;
  }
  bool sample_due(const LoadingLoop& loop, const StressState&, double gamma) const override {
    return std::abs(gamma - loop.last_sample_strain()) >= strain_per_sample_;
  }
  void report(LoadingLoop& loop, uint64_t steps, double gamma, const StressState& st,
              int64_t half_cycles) const override {
    if (steps % check_interval != 0) return;
    // Quarter, then half-cycles of a half each: the fraction of the path done.
    const double path = in_cycles_ ? 0.25 + 0.5 * (half_cycles - 1) : 0.0;
    report_progress(loop, std::min(1.0, path / (2.0 * cycles_ + 0.25)), completed_, cycles_, gamma,
                    st, 4);
  }

  nlohmann::json summary(const CycleRecord& record) const {
    return {{"control", "strain"},
            {"strain_amplitude", amplitude_},
            {"cycles", completed_},
            {"loops", loops_},
            {"half_cycles_to_initial_liquefaction", record.liquefaction_cycle},
            {"reversals", record.reversals},
            {"stopped_at_liquefaction", record.stopped_at_liquefaction}};
  }

 private:
  bool reaches_amplitude(double gamma, int direction) const {
    return direction * (gamma - center_) >= amplitude_;
  }
  const int64_t cycles_;
  const double amplitude_, p0_, center_, strain_per_sample_;
  int64_t completed_ = 0;
  bool in_cycles_ = false;  // past the first quarter, the virgin loading to +gamma_a
  double time_ = 0.0;       // s, at the last check
  HysteresisLoop hysteresis_;
  nlohmann::json loops_ = nlohmann::json::array();
};

void cyclic(StageRun& run) {
  apply_numerics(run);
  const CyclicStart start = read_start(run);
  const CyclicSettings& set = start.section;
  LoadingLoop loop(run, start.numerics, "cyclic", start.strain_reference_m);
  // Either mode's cycles and summary, with the liquefied rate's keys.
  auto cycles_with = [&](auto&& control) {
    const CycleRecord record = run_cycles(run, loop, set, start.p0, control);
    nlohmann::json summary = control.summary(record);
    add_liquefied_rate(summary, set, record);
    return summary;
  };
  nlohmann::json summary = set.strain_control
                               ? cycles_with(StrainControl(set, start.p0, loop.strain()))
                               : cycles_with(StressControl(set, start.p0));
  finish_cyclic(run, loop, set.rate, std::move(summary));
}

}  // namespace

int main(int argc, char** argv) {
  StageSpec spec;
  spec.executable = "dem-cyclic";
  spec.protocol = cyclic;
  return stage_main(argc, argv, spec);
}
