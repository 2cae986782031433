// The energy ledger closes: boundary work = change of kinetic + strain energy + heat from the
// sliders and dashpots, to the integration error. Oracle: the balance of a conservative
// integrator holds to O(dt) per step; we allow 2e-3 of the work over thousands of steps.
#include <gtest/gtest.h>

#include <cmath>

#include "dem/measure.hpp"
#include "scene_helpers.hpp"

namespace dem {
namespace {

struct Balance {
  double work, heat, mechanical_change;
  double closure() const { return mechanical_change + heat - work; }
};

Balance run_and_balance(System& s, int steps) {
  s.compute_forces();
  const Measurements m0 = measure(s);
  const EnergyLedger e0 = s.energy;
  for (int k = 0; k < steps; ++k) {
    s.advance();
    s.compute_forces();
  }
  const Measurements m = measure(s);
  return {s.energy.boundary_work - e0.boundary_work, s.energy.dissipated() - e0.dissipated(),
          m.kinetic_energy + m.strain_energy - m0.kinetic_energy - m0.strain_energy};
}

// 0.8 x the critical estimate of the damped N4000 packing: stable (the shared benchmark's dt,
// 1.04 x the estimate, is not for the rotational mode of this law).
constexpr double stable_dt = 0.8 * 7.27683e-08;

// The sheared packing's closure is the integration error of the springs (their force moves on
// the velocity half a step old, the kinetic energy on the step's instant): -3.1e-3 of the work
// at this step, -1.0e-3 at half of it and -3.9e-4 at a quarter, measured. The dashpots' heat
// is booked at the step's instant and is the small-step limit already (below).
TEST(EnergyBalance, LeesEdwardsShearClosesToTheWork) {
  System s = test::sheared_bench_packing(10.0, stable_dt);
  const Balance b = run_and_balance(s, 1000);
  EXPECT_GT(b.work, 0.0);
  EXPECT_GT(s.energy.slip, 0.0);
  EXPECT_GT(s.energy.rolling_slip, 0.0);
  EXPECT_GT(s.energy.damping, 0.0);
  EXPECT_LT(std::abs(b.closure()), 4e-3 * b.work)
      << "work " << b.work << " heat " << b.heat << " mechanical change " << b.mechanical_change;
}

TEST(EnergyBalance, ReversedShearStillDoesPositiveWork) {
  System s = test::sheared_bench_packing(-10.0, stable_dt);
  const Balance b = run_and_balance(s, 1000);
  EXPECT_GT(b.work, 0.0);
  EXPECT_LT(std::abs(b.closure()), 4e-3 * b.work);
}

TEST(EnergyBalance, DashpotHeatIsTheSmallStepLimitAndTheClosureConverges) {
  // The same 75 us of shear at the step and at half of it. Measured: the dashpot heat moves by
  // 1.3e-4 of itself (booked at the force's own half-step-old velocities alone it is 0.85 %
  // above the limit at this step, a part lambda dt / 2 of it), and the closure falls to a third.
  System coarse = test::sheared_bench_packing(10.0, stable_dt);
  const Balance c = run_and_balance(coarse, 1000);
  System fine = test::sheared_bench_packing(10.0, 0.5 * stable_dt);
  const Balance f = run_and_balance(fine, 2000);
  EXPECT_NEAR(coarse.energy.damping / fine.energy.damping, 1.0, 1e-3);
  EXPECT_LT(std::abs(f.closure()), 0.5 * std::abs(c.closure()));
}

TEST(EnergyBalance, IsotropicCompressionThroughTheCellClosesToTheWork) {
  Material m;
  System s = test::load_bench_packing(test::bench_path("packing_N4000.csv"), m);
  s.numerics.skin = 1e-5;
  s.numerics.dt = stable_dt;
  const double rate = -5.0;  // 1/s per axis
  s.cell.strain_rate = Vec3::Constant(rate);
  s.initialize();
  s.add_affine_velocity(Vec3::Constant(rate), 0.0);
  const Balance b = run_and_balance(s, 1000);
  EXPECT_GT(b.work, 0.0);
  EXPECT_LT(std::abs(b.closure()), 2e-3 * b.work)
      << "work " << b.work << " heat " << b.heat << " mechanical change " << b.mechanical_change;
}

TEST(EnergyBalance, UndampedFrictionlessWallSqueezeStoresTheWork) {
  // A grain between two single-pebble walls, the top one pressing down at constant speed: with
  // no dashpots and no friction all the wall work ends up as strain and kinetic energy.
  Material m = test::undamped();
  m.mu = 0.0;
  m.mu_r = 0.0;
  System s = test::grain_between_pebbles(m, 0.0);
  s.walls.top().velocity = Vec3(0, 0, -1e-3);
  s.numerics.dt = 1e-8;
  s.numerics.skin = 1e-6;
  s.initialize();
  const Balance b = run_and_balance(s, 20000);  // 0.2 ms at 1 mm/s: 2e-7 m of squeeze
  EXPECT_GT(b.work, 0.0);
  EXPECT_EQ(b.heat, 0.0);
  EXPECT_LT(std::abs(b.closure()), 2e-3 * b.work)
      << "work " << b.work << " mechanical change " << b.mechanical_change;
}

TEST(EnergyBalance, AnAffineVelocityKickIsBookedAsBoundaryWork) {
  // Oracle: the kick changes no position and no force, so the kinetic energy it adds is the
  // whole change of the mechanical energy and must equal the work booked, to round-off; the
  // opposite kick takes it back out.
  Material m;
  System s = test::load_bench_packing(test::bench_path("packing_N4000.csv"), m);
  s.numerics.dt = stable_dt;
  s.initialize();
  s.compute_forces();
  const double kinetic0 = measure(s).kinetic_energy;
  const double work0 = s.energy.boundary_work;
  const Vec3 rates(-5.0, 2.0, 1.0);  // 1/s
  s.add_affine_velocity(rates, 3.0);
  const double added = measure(s).kinetic_energy - kinetic0;
  EXPECT_GT(added, 0.0);
  EXPECT_NEAR(s.energy.boundary_work - work0, added, 1e-9 * added);
  s.add_affine_velocity(-rates, -3.0);
  EXPECT_NEAR(s.energy.boundary_work - work0, measure(s).kinetic_energy - kinetic0, 1e-9 * added);
}

}  // namespace
}  // namespace dem
