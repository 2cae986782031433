#pragma once
// The explicit scheme's stability limits: the step estimate a stage starts from, and the bound
// that the shear dashpots of sliding contacts set on it, refreshed at every rebuild.
#include <cstdint>
#include <vector>

namespace dem {

class System;

// The time step as a fraction of critical_time_step that every stage and tool uses unless told
// otherwise (numerics.dt_factor): the collisions are within 0.6 % of the law there
// (docs/reliability.md), with a margin below the estimate's limit of 1.
inline constexpr double default_dt_factor = 0.8;

// The largest step factor at which a frictionless collapse that only the normal dashpot damps
// keeps its energy closure within 0.012 of the boundary work. Such a collapse passes each joule
// through many collisions before the dashpot takes it, and each collision's integration error
// is second order in the step: measured on 200 grains, the closure is 0.048 exp(-3.3 beta_n)
// (dt_factor / 0.8)^2 at most, whatever k_n and the compression rate (docs/reliability.md).
// 0.4 at beta_n = 0, above default_dt_factor from beta_n = 0.42 on.
double weakly_damped_collapse_dt_factor(double beta_n);

// Friction below which a packing's collapse or shear is damped mainly by its normal dashpots
// (every contact slides, or nearly), so that the step above bounds its accuracy.
inline constexpr double weakly_damped_friction = 0.1;

// The step factor a stage of a law with friction mu runs at, asked for dt_factor: dt_factor,
// or weakly_damped_collapse_dt_factor(beta_n) where that is smaller and mu is below
// weakly_damped_friction. Table 1's law (mu 0.36) keeps dt_factor.
double accurate_dt_factor(double dt_factor, double mu, double beta_n);

// k / (sqrt(1 + beta^2) - beta)^2: the stiffness whose undamped limit equals the damped one.
double dashpot_effective_stiffness(double k, double beta);

// Critical time step estimate (s), the smaller of two per-grain limits, with density scaling:
//  - the spring-dashpot modes: min(sqrt(m/k_tran), sqrt(I/k_rot)) with dashpot-corrected
//    stiffnesses summed over the grain's contacts (at least six equal-size partners),
//    k_rot = sum(k_s,eff l^2 + k_r);
//  - the viscous modes of sliding contacts: 2 / lambda (sliding_dashpot_step_limit), with
//    lambda over the same contacts (again at least six equal-size partners).
double critical_time_step(const System& s);
// The first of the two alone: the spring-dashpot estimate, without the viscous bound.
double spring_dashpot_time_step(const System& s);

// The viscous modes of sliding contacts. A sliding contact's tangential force is the shear
// dashpot's -c v_s (Eq 6, c = 2 beta_s sqrt(m_c k_s)) beside a capped spring, and without
// friction it is the dashpot alone. If all of a grain's contacts slide at once, its spin is
// damped at up to lambda_spin = sum c l^2 / I and its translation at up to
// lambda_translation = sum c / m, each over its contacts (exact for Z pebbles in a plane),
// and the leap-frog step multiplies that mode by 1 - lambda dt: it decays only while
// lambda dt < 2. Unlike the spring modes, whose stiffnesses sum under a
// square root, lambda grows with the coordination number itself, so no fixed estimate bounds
// it in a packing that densifies.
class SlidingDashpotRates {
 public:
  explicit SlidingDashpotRates(const System& s);
  // A touching pair: particles a and b (a == b for a grain against its own image), overlap
  // in m. Wall pebbles are fixed: against one, m_c is the grain's mass.
  void add_contact(uint32_t a, uint32_t b, double overlap);
  // 2 / max over grains of max(lambda_spin, lambda_translation) (s); +infinity without a
  // shear dashpot. With `at_least_six`, each grain counts as touching at least six partners
  // of its own size (6 c r^2 / I), as the spring estimate does.
  double step_limit(bool at_least_six) const;

 private:
  const System& system_;
  double coefficient_;                      // 2 beta_s sqrt(k_s) (sqrt(N/m))
  std::vector<double> spin_, translation_;  // 1/s, per particle
};

// 2 / lambda over the contacts touching now, from the neighbour list (no floor): the step the
// rebuild check holds the scene to (System::numerics.sliding_dashpot_fraction).
double sliding_dashpot_step_limit(const System& s);

}  // namespace dem
