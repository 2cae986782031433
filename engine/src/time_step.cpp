#include "dem/time_step.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

#include "dem/neighbor_search.hpp"
#include "dem/system.hpp"

namespace dem {

double weakly_damped_collapse_dt_factor(double beta_n) {
  const double fitted_closure_at_default = 0.048;  // at beta_n = 0, dt_factor 0.8
  const double closure_decay_per_beta = 3.3;
  const double target_closure = 0.012;
  return default_dt_factor * std::sqrt(target_closure / fitted_closure_at_default) *
         std::exp(0.5 * closure_decay_per_beta * beta_n);
}

double accurate_dt_factor(double dt_factor, double mu, double beta_n) {
  if (!(mu < weakly_damped_friction)) return dt_factor;
  return std::min(dt_factor, weakly_damped_collapse_dt_factor(beta_n));
}

double dashpot_effective_stiffness(double k, double beta) {
  const double s = std::sqrt(1.0 + beta * beta) - beta;
  return k / (s * s);
}

SlidingDashpotRates::SlidingDashpotRates(const System& s)
    : system_(s),
      coefficient_(2.0 * s.material.beta_s * std::sqrt(s.material.ks)),
      spin_(s.particles.size(), 0.0),
      translation_(s.particles.size(), 0.0) {}

void SlidingDashpotRates::add_contact(uint32_t a, uint32_t b, double overlap) {
  const Particles& p = system_.particles;
  const double scale = system_.numerics.mass_scale;
  // Inverse masses with the scaling; a wall pebble does not move.
  auto inverse_mass = [&](uint32_t i) {
    return p.kind[i] == Kind::grain ? 1.0 / (scale * p.mass[i]) : 0.0;
  };
  const double inverse_sum = inverse_mass(a) + inverse_mass(b);
  if (!(inverse_sum > 0.0)) return;
  const double c = coefficient_ * std::sqrt(1.0 / inverse_sum);  // N s/m
  for (uint32_t i : {a, b}) {
    if (p.kind[i] != Kind::grain) continue;
    const double lever = p.radius[i] - 0.5 * overlap;
    spin_[i] += c * lever * lever / (scale * p.inertia[i]);
    translation_[i] += c * inverse_mass(i);
  }
}

double SlidingDashpotRates::step_limit(bool at_least_six) const {
  const Particles& p = system_.particles;
  const double scale = system_.numerics.mass_scale;
  double largest = 0.0;  // 1/s
  for (size_t i = 0; i < p.size(); ++i) {
    if (p.kind[i] != Kind::grain) continue;
    // Every contact counted at its full lever, as if all lay in the plane across the spin:
    // exact on pebbles in a plane, and the bound that measurement asks for in a packing
    // (docs/reliability.md: the largest eigenvalue of the sum of c l^2 (1 - n n^T) / I, the
    // same grain's exact rate with its neighbours held, left dense frictionless packings
    // unstable).
    double rate = std::max(spin_[i], translation_[i]);
    if (at_least_six) {
      // Six partners of the grain's own size: m_c = m/2, lever r.
      const double mass = scale * p.mass[i];
      const double c = coefficient_ * std::sqrt(0.5 * mass);
      const double r = p.radius[i];
      rate = std::max(rate, 6.0 * c * std::max(r * r / (scale * p.inertia[i]), 1.0 / mass));
    }
    largest = std::max(largest, rate);
  }
  return largest > 0.0 ? 2.0 / largest : std::numeric_limits<double>::infinity();
}

namespace {

// Both parts of the estimate over one search for the touching pairs.
struct StepEstimate {
  double spring_dashpot;    // s
  double sliding_dashpots;  // s
};

StepEstimate estimate_steps(const System& s) {
  const Particles& p = s.particles;
  const Material& m = s.material;
  const double kn_eff = dashpot_effective_stiffness(m.kn, m.beta_n);
  const double ks_eff = dashpot_effective_stiffness(m.ks, m.beta_s);
  const bool rolling = m.has_rolling();
  std::vector<double> k_tran(p.size(), 0.0), k_rot(p.size(), 0.0);
  SlidingDashpotRates sliding(s);
  // Touching pairs now, found afresh so that the estimate needs no initialised system.
  std::vector<PairCandidate> touching;
  find_pairs(p.x, p.radius, p.kind, s.cell, 0.0, touching);
  for (const PairCandidate& pc : touching) {
    const uint32_t i = pc.a, j = pc.b;
    const Vec3 d = p.x[j] + s.cell.image_shift(pc.image) - p.x[i];
    const double reach = p.radius[i] + p.radius[j];
    const double dist = d.norm();
    if (dist >= reach) continue;
    const double overlap = reach - dist;
    sliding.add_contact(i, j, overlap);
    const double rbar = p.radius[i] * p.radius[j] / reach;
    const double kr = rolling ? m.ks * rbar * rbar : 0.0;
    for (uint32_t b : {i, j}) {
      const double lever = p.radius[b] - 0.5 * overlap;
      k_tran[b] += kn_eff;
      k_rot[b] += ks_eff * lever * lever + kr;
    }
  }
  double dt = std::numeric_limits<double>::infinity();
  for (size_t b = 0; b < p.size(); ++b) {
    if (p.kind[b] != Kind::grain) continue;
    const double r = p.radius[b];
    // A grain with few contacts now may have six soon: never estimate from fewer.
    const double kr_floor = rolling ? m.ks * 0.25 * r * r : 0.0;
    const double kt = std::max(k_tran[b], 6.0 * kn_eff);
    const double kq = std::max(k_rot[b], 6.0 * (ks_eff * r * r + kr_floor));
    const double mass = s.numerics.mass_scale * p.mass[b];
    const double inertia = s.numerics.mass_scale * p.inertia[b];
    dt = std::min({dt, std::sqrt(mass / kt), std::sqrt(inertia / kq)});
  }
  return {dt, sliding.step_limit(true)};
}

}  // namespace

double spring_dashpot_time_step(const System& s) {
  return estimate_steps(s).spring_dashpot;
}

double critical_time_step(const System& s) {
  const StepEstimate e = estimate_steps(s);
  return std::min(e.spring_dashpot, e.sliding_dashpots);
}

double sliding_dashpot_step_limit(const System& s) {
  const Particles& p = s.particles;
  const PairList& pairs = s.pairs;
  SlidingDashpotRates sliding(s);
  for (size_t c = 0; c < pairs.size(); ++c) {
    const uint32_t i = pairs.p1[c], j = pairs.p2[c];
    const Vec3 d = p.x[j] + s.cell.image_shift(pairs.image[c]) - p.x[i];
    const double reach = p.radius[i] + p.radius[j];
    const double dist = d.norm();
    if (dist < reach) sliding.add_contact(i, j, reach - dist);
  }
  return sliding.step_limit(false);
}

}  // namespace dem
