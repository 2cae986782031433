// The shear dashpot of a sliding contact, alone: without friction (mu = mu_r = 0) every
// touching contact slides, its spring force is capped at zero, and the only tangential force
// is the dashpot's -c v_s with c = 2 beta_s sqrt(m_c k_s) (Eq 6, dashpot_mode 0). A grain's
// spin on Z fixed pebbles in one plane is then damped explicitly, at the rate
// lambda = Z c l^2 / I: each leap-frog step multiplies omega by exactly 1 - lambda dt, which
// decays only while lambda dt < 2. lambda grows with Z itself, so the step estimate bounds it
// separately (2 / lambda, SlidingDashpotRates), and each rebuild holds the step to
// dt_factor times that bound over the contacts touching then (System::numerics).
#include <gtest/gtest.h>

#include <cmath>
#include <numbers>

#include "dem/system.hpp"

namespace dem {
namespace {

struct SpinRun {
  double lambda_dt = 0.0;      // Z c l^2 / I times dt
  double first_dt = 0.0;       // s
  double first_factor = 0.0;   // omega after one step over omega before
  double third_factor = 0.0;   // the same at the third step
  double spin_after = 0.0;     // rad/s after 200 steps, from 1 rad/s
  uint64_t step_cuts = 0;      // rebuilds that cut the step
  double lambda_dt_end = 0.0;  // lambda dt after the 200 steps
  double spin_energy = 0.0;    // J, I omega^2 / 2 at the start (omega of the half step)
  double damping_heat = 0.0;   // J, the ledger's dashpot heat over the 200 steps
  double other_heat = 0.0;     // J, slip and rolling heat and boundary work (none here)
};

// spring_estimate_only: the step from the spring-dashpot modes alone (the estimate without its
// viscous bound). hold_fraction > 0: the rebuilds hold the step to it (a skin of 1 nm, which
// the grain's drift of 1 m/s along z, damped by 93 % in the first step, uses at once).
SpinRun spin_on_pebbles(int pebbles, double dt_factor, bool spring_estimate_only = false,
                        double hold_fraction = 0.0) {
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
  const Vec3 drift = hold_fraction > 0.0 ? Vec3(0.0, 0.0, 1.0) : Vec3::Zero();  // m/s
  s.particles.add(100, Kind::grain, rg, m.density, centre, drift, Vec3(0.0, 0.0, 1.0));
  s.numerics.skin = hold_fraction > 0.0 ? 1e-9 : 1e-6;
  s.numerics.dt = 1e-9;
  s.initialize();
  s.numerics.dt =
      dt_factor * (spring_estimate_only ? spring_dashpot_time_step(s) : critical_time_step(s));
  s.numerics.sliding_dashpot_fraction = hold_fraction;

  const double mass = sphere_mass(rg, m.density);
  const double inertia = sphere_inertia(rg, mass);
  const double lever = rg - 0.5 * overlap;
  const double c = 2.0 * m.beta_s * std::sqrt(mass * m.ks);  // m_c = m: the pebbles are fixed
  SpinRun run;
  run.lambda_dt = pebbles * c * lever * lever / inertia * s.numerics.dt;
  run.first_dt = s.numerics.dt;
  auto spin = [&] { return s.particles.w[s.particles.index_of(100)].z(); };
  for (int step = 0; step < 200; ++step) {
    const double before = spin();
    s.run(1);
    const double factor = spin() / before;
    if (step == 0) run.first_factor = factor;
    if (step == 2) run.third_factor = factor;
  }
  run.spin_energy = 0.5 * inertia * 1.0 * 1.0;
  run.damping_heat = s.energy.damping;
  run.other_heat = std::fabs(s.energy.slip) + std::fabs(s.energy.rolling_slip) +
                   std::fabs(s.energy.boundary_work);
  run.spin_after = std::fabs(spin());
  run.step_cuts = s.numerics.step_cuts;
  run.lambda_dt_end = run.lambda_dt / run.first_dt * s.numerics.dt;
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

TEST(SlidingDashpot, TheEstimateHoldsLambdaDtToTwiceTheFactorWhereItBinds) {
  // On 8-12 pebbles the spring estimate alone gave lambda dt 2.08-2.55 at dt_factor 0.8, and
  // the spin grew from 1 to 1e6-1e7 rad/s within 200 steps (the period-2 mode).
  for (int pebbles : {8, 10, 12}) {
    SCOPED_TRACE(::testing::Message() << pebbles << " pebbles, dt_factor 0.8");
    const SpinRun r = spin_on_pebbles(pebbles, 0.8);
    EXPECT_NEAR(r.lambda_dt, 1.6, 1e-9);  // 0.8 x 2, the limit binding
    EXPECT_NEAR(r.first_factor, 1.0 - r.lambda_dt, 1e-9);
    EXPECT_NEAR(r.third_factor, 1.0 - r.lambda_dt, 1e-9);
    EXPECT_LT(r.spin_after, 1e-6);  // 0.6^200
  }
}

TEST(SlidingDashpot, TheLedgerBooksTheSpinsEnergyAsDashpotHeatAndNoMore) {
  // Only the shear dashpots act (the normal springs hold still), so the heat must be the spin's
  // energy: the leap-frog's kinetic energy moves by T . w dt per step with w the spin of the
  // step's instant, w_half (1 - lambda dt / 2). Booked at w_half alone, the heat summed over the
  // geometric decay to I w0^2 / (2 - lambda dt): 2.5 times the energy at lambda dt = 1.6. The
  // grain's own decay rate is Z times its contact's (each pebble's dashpot damps the one spin),
  // so a contact's own estimate of the step's instant does not reach it either.
  for (const auto& [pebbles, dt_factor] :
       {std::pair{2, 0.8}, {6, 0.8}, {12, 0.8}, {4, 0.4}, {12, 0.4}}) {
    SCOPED_TRACE(::testing::Message() << pebbles << " pebbles, dt_factor " << dt_factor);
    const SpinRun r = spin_on_pebbles(pebbles, dt_factor);
    ASSERT_LT(r.spin_after, 1e-6);  // at rest: what is left is below 1e-12 of the energy
    EXPECT_NEAR(r.damping_heat / r.spin_energy, 1.0, 1e-9);
    EXPECT_LT(r.other_heat, 1e-12 * r.spin_energy);
  }
}

TEST(SlidingDashpot, WithoutTheBoundPastLambdaDtOfTwoTheSpinGrows) {
  // The oracle behind the bound: the same grain at the step the spring estimate alone gives,
  // dt_factor 0.8 on 10 pebbles (lambda dt 2.33), grows by |1 - lambda dt| per step.
  SpinRun r = spin_on_pebbles(10, 0.8, /*spring_estimate_only=*/true);
  EXPECT_GT(r.lambda_dt, 2.0);
  EXPECT_NEAR(r.first_factor, 1.0 - r.lambda_dt, 1e-9);
  EXPECT_GT(r.spin_after, 1e3);
}

TEST(SlidingDashpot, ARebuildCutsTheStepOnceTheContactsNeedIt) {
  // A step past the bound (lambda dt 2.33), as a stage that began on a looser packing would
  // carry: the first rebuild cuts it to dt_factor of the bound over the contacts touching then.
  SpinRun r = spin_on_pebbles(10, 0.8, /*spring_estimate_only=*/true, /*hold_fraction=*/0.8);
  // The drift moves the grain out of the pebbles' plane: the levers lengthen by parts in 1e9
  // and a later rebuild may cut again by as much.
  EXPECT_GE(r.step_cuts, 1u);
  EXPECT_NEAR(r.lambda_dt_end, 1.6, 1e-8);
  EXPECT_LT(r.spin_after, 1e-3);
}

}  // namespace
}  // namespace dem
