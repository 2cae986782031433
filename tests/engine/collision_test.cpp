// Two-sphere impacts through the full System (neighbour list, kernel, integrator): restitution,
// contact duration and maximum overlap against the linear spring-dashpot theory, at the
// production time step (numerics.dt_factor 0.8 of the critical estimate) and below it.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <numbers>

#include "dem/impact.hpp"
#include "dem/measure.hpp"
#include "dem/time_step.hpp"
#include "scene_helpers.hpp"

namespace dem {
namespace {

Material with_beta(double beta) {
  Material m;
  m.beta_n = m.beta_s = beta;
  return m;
}

TEST(NormalImpact, RestitutionFollowsBetaWhenResolvedFinely) {
  for (double beta : {0.0, 0.1, 0.45, 0.8}) {
    Impact c;
    // Heavy damping leaves a tiny rebound velocity: resolve the contact finer.
    c.steps_per_contact = beta > 0.5 ? 2000 : 200;
    const ImpactSpread r = impact_over_phases(with_beta(beta), c, test::theory_restitution(beta));
    EXPECT_LT(r.worst_error, 0.002) << "beta " << beta;
  }
  EXPECT_NEAR(test::theory_restitution(0.45), 0.2053, 1e-4);
}

// Each collision's error is second order in the step, and a weakly damped collapse passes its
// energy through many of them: its step factor follows the closure measured on the fuzz scenes,
// 0.048 exp(-3.3 beta_n) (dt_factor / 0.8)^2, held to 0.012. At Table 1's beta_n = 0.45 it
// lies above the default, so the paper's generation keeps the default step.
TEST(NormalImpact, AWeaklyDampedCollapseStepHoldsItsClosureAndSparesTable1) {
  EXPECT_NEAR(weakly_damped_collapse_dt_factor(0.0), 0.4, 1e-12);
  for (double beta : {0.0, 0.1, 0.2, 0.3}) {
    const double f = weakly_damped_collapse_dt_factor(beta);
    const double closure = 0.048 * std::exp(-3.3 * beta) * std::pow(f / 0.8, 2);
    EXPECT_NEAR(closure, 0.012, 1e-12) << "beta_n " << beta;
  }
  EXPECT_GT(weakly_damped_collapse_dt_factor(0.45), default_dt_factor);
  // Only a nearly frictionless law takes it, and never above the factor asked for.
  EXPECT_EQ(accurate_dt_factor(0.8, 0.36, 0.1), 0.8);
  EXPECT_EQ(accurate_dt_factor(0.8, 0.0, 0.1), weakly_damped_collapse_dt_factor(0.1));
  EXPECT_EQ(accurate_dt_factor(0.3, 0.0, 0.1), 0.3);
  EXPECT_EQ(accurate_dt_factor(0.8, 0.0, 0.45), 0.8);
}

// The oracle of the production step: e = exp(-pi beta / sqrt(1 - beta^2)) within 3 % at
// dt_factor 0.8 and 2 % at 0.5, for equal grains of each size and the smallest against the
// largest, head-on, oblique (a tangential speed of half the normal one, sliding at mu 0.36 for
// part of the contact) and rolling (the same, grain 2 spinning so that the contact point does
// not slide), wherever in a step the contact starts.
TEST(NormalImpact, RestitutionAtTheProductionStep) {
  const double radii[][2] = {{7e-5, 7e-5}, {9e-5, 9e-5}, {1.15e-4, 1.15e-4}, {7e-5, 1.15e-4}};
  const char* kinds[] = {"head-on", "oblique", "rolling"};
  for (double beta : {0.45, 0.1}) {
    const double theory = test::theory_restitution(beta);
    for (const auto& r : radii) {
      for (int kind = 0; kind < 3; ++kind) {
        for (double factor : {0.8, 0.5}) {
          Impact c;
          c.r1 = r[0];
          c.r2 = r[1];
          if (kind > 0) c.v_tangential = 0.05;
          if (kind == 2) c.spin = c.v_tangential / c.r2;
          c.dt_factor = factor;
          const ImpactSpread s = impact_over_phases(with_beta(beta), c, theory);
          EXPECT_LT(s.worst_error, factor > 0.6 ? 0.03 : 0.02)
              << "beta " << beta << ", radii " << r[0] << " " << r[1] << ", " << kinds[kind]
              << ", dt_factor " << factor << ", " << s.steps << " steps";
        }
      }
    }
  }
}

// Without dashpots the spring's impulse across the step boundary decides the energy: within
// 1 % at dt_factor 0.8 and 1e-3 at 0.5, head-on, oblique and rolling (frictionless and without
// rolling resistance, so that nothing else takes energy).
TEST(NormalImpact, UndampedCollisionConservesEnergyAtTheProductionStep) {
  Material m = test::undamped();
  m.mu = 0.0;
  m.mu_r = 0.0;
  for (const double r2 : {7e-5, 9e-5, 1.15e-4}) {
    for (int kind = 0; kind < 3; ++kind) {
      for (double factor : {0.8, 0.5}) {
        Impact c;
        c.r1 = 7e-5;
        c.r2 = r2;
        if (kind > 0) c.v_tangential = 0.05;
        if (kind == 2) c.spin = c.v_tangential / c.r2;
        c.dt_factor = factor;
        const ImpactSpread s = impact_over_phases(m, c, 1.0);
        EXPECT_LT(s.worst_energy_error, factor > 0.6 ? 0.01 : 1e-3)
            << "r2 " << r2 << ", kind " << kind << ", dt_factor " << factor;
      }
    }
  }
}

TEST(NormalImpact, ContactDurationMatchesDampedHalfPeriod) {
  Material m;  // beta = 0.45
  Impact c;
  c.steps_per_contact = 200;
  const ImpactResult r = impact(m, c);
  const double mass = sphere_mass(9e-5, m.density);
  const double omega0 = std::sqrt(m.kn / (0.5 * mass));
  const double tc = std::numbers::pi / (omega0 * std::sqrt(1 - m.beta_n * m.beta_n));
  // One step resolution at ~220 steps per contact.
  EXPECT_NEAR(r.duration, tc, 0.01 * tc);
  EXPECT_NEAR(tc, 1.23e-6, 0.01e-6);  // physics.md: equal 0.18 mm spheres
}

TEST(NormalImpact, UnequalSizesUseReducedMass) {
  Material m = test::undamped();
  Impact c;
  c.r1 = 7e-5;
  c.r2 = 1.15e-4;
  c.v_normal = 0.2;
  c.steps_per_contact = 300;
  const ImpactResult r = impact(m, c);
  const double m1 = sphere_mass(c.r1, m.density), m2 = sphere_mass(c.r2, m.density);
  const double mc = m1 * m2 / (m1 + m2);
  EXPECT_NEAR(r.restitution, 1.0, 1e-3);
  const double peak = c.v_normal * std::sqrt(mc / m.kn);
  EXPECT_NEAR(r.max_overlap, peak, 0.005 * peak);
  const double tc = std::numbers::pi * std::sqrt(mc / m.kn);
  EXPECT_NEAR(r.duration, tc, 0.01 * tc);
  const ImpactResult rd = impact(Material{}, c);
  EXPECT_NEAR(rd.restitution, test::theory_restitution(0.45),
              0.01 * test::theory_restitution(0.45));
}

TEST(NormalImpact, NoTensionModeRestitutesMore) {
  Material m;
  m.dashpot_mode = DashpotMode::no_tension;
  Impact c;
  c.steps_per_contact = 200;
  const ImpactResult r = impact(m, c);
  EXPECT_GT(r.restitution, test::theory_restitution(0.45) + 0.01);
}

}  // namespace
}  // namespace dem
