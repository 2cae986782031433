// The shear dashpot of a sliding contact, alone: without friction (mu = mu_r = 0) every
// touching contact slides, its spring force is capped at zero, and the only tangential force
// is the dashpot's -c v_s with c = 2 beta_s sqrt(m_c k_s) (Eq 6, dashpot_mode 0). A grain's
// spin on Z fixed pebbles in one plane is then damped explicitly, at the rate
// lambda = Z c l^2 / I: each leap-frog step multiplies omega by exactly 1 - lambda dt, which
// decays only while lambda dt < 2. The time step estimate bounds spring-dashpot modes, whose
// stiffness sums under a square root, while lambda grows with Z itself: at dt_factor 0.8 a
// frictionless grain on 8 pebbles (m_c = m) is past the bound (docs/reliability.md).
#include <gtest/gtest.h>

#include <cmath>
#include <numbers>

#include "dem/system.hpp"

namespace dem {
namespace {

struct SpinRun {
  double lambda_dt;     // Z c l^2 / I times dt
  double first_factor;  // omega after one step over omega before
  double third_factor;  // the same at the third step
  double spin_after;    // rad/s after 200 steps, from 1 rad/s
};

SpinRun spin_on_pebbles(int pebbles, double dt_factor) {
  Material m;  // Table 1 but frictionless
  m.mu = 0.0;
  m.mu_r = 0.0;
  System s;
  s.material = m;
  s.cell.periodic = {true, true, false};
  s.cell.lengths = Vec3(2e-3, 2e-3, 2e-3);
  const double rp = 9e-5, rg = 1e-4, overlap = 1e-7;  // m
  const Vec3 centre(1e-3, 1e-3, 1e-3);
  Wall bottom, top;
  for (int k = 0; k < pebbles; ++k) {
    const double a = 2.0 * std::numbers::pi * k / pebbles;
    const Vec3 at = centre + (rp + rg - overlap) * Vec3(std::cos(a), std::sin(a), 0.0);
    (k % 2 ? top : bottom)
        .pebbles.push_back(
            static_cast<uint32_t>(s.particles.add(k, Kind::wall, rp, m.density, at)));
  }
  bottom.z = centre.z() - 1e-6;
  top.z = centre.z() + 1e-6;
  bottom.pebble_radius = top.pebble_radius = rp;
  s.walls.list = {bottom, top};
  s.particles.add(100, Kind::grain, rg, m.density, centre, Vec3::Zero(), Vec3(0.0, 0.0, 1.0));
  s.numerics.skin = 1e-6;
  s.numerics.dt = 1e-9;
  s.initialize();
  s.numerics.dt = dt_factor * critical_time_step(s);

  const double mass = sphere_mass(rg, m.density);
  const double inertia = sphere_inertia(rg, mass);
  const double lever = rg - 0.5 * overlap;
  const double c = 2.0 * m.beta_s * std::sqrt(mass * m.ks);  // m_c = m: the pebbles are fixed
  SpinRun run{pebbles * c * lever * lever / inertia * s.numerics.dt, 0.0, 0.0, 0.0};
  auto spin = [&] { return s.particles.w[s.particles.index_of(100)].z(); };
  for (int step = 0; step < 200; ++step) {
    const double before = spin();
    s.run(1);
    const double factor = spin() / before;
    if (step == 0) run.first_factor = factor;
    if (step == 2) run.third_factor = factor;
  }
  run.spin_after = std::fabs(spin());
  return run;
}

TEST(SlidingDashpot, SpinOfAFrictionlessGrainIsDampedByOneMinusLambdaDtPerStep) {
  for (const auto& [pebbles, dt_factor] :
       {std::pair{2, 0.8}, {4, 0.8}, {6, 0.8}, {4, 0.4}, {8, 0.4}, {12, 0.4}}) {
    SCOPED_TRACE(::testing::Message() << pebbles << " pebbles, dt_factor " << dt_factor);
    const SpinRun r = spin_on_pebbles(pebbles, dt_factor);
    EXPECT_LT(r.lambda_dt, 2.0);
    // Round-off only: the factor is the same arithmetic every step (1e-9).
    EXPECT_NEAR(r.first_factor, 1.0 - r.lambda_dt, 1e-9);
    EXPECT_NEAR(r.third_factor, 1.0 - r.lambda_dt, 1e-9);
    EXPECT_LT(r.spin_after, 1e-6);
  }
}

TEST(SlidingDashpot, PastLambdaDtOfTwoTheSpinGrowsAtTheProductionStep) {
  for (int pebbles : {8, 10, 12}) {
    SCOPED_TRACE(::testing::Message() << pebbles << " pebbles, dt_factor 0.8");
    const SpinRun r = spin_on_pebbles(pebbles, 0.8);
    EXPECT_GT(r.lambda_dt, 2.0);
    EXPECT_NEAR(r.first_factor, 1.0 - r.lambda_dt, 1e-9);
    EXPECT_NEAR(r.third_factor, 1.0 - r.lambda_dt, 1e-9);
    EXPECT_GT(r.spin_after, 1e3);  // the period-2 mode grows
  }
}

}  // namespace
}  // namespace dem
