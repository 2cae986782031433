// Love-Weber stress against hand computation and tensor rotation; fast kernel against the
// reference kernel; thread-count independence.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdlib>

#include "dem/measure.hpp"
#include "dem/reference_kernel.hpp"
#include "scene_helpers.hpp"

#ifdef _OPENMP
#include <omp.h>
#endif

namespace dem {
namespace {

TEST(Stress, SimpleCubicLatticeGivesKnDeltaOverSpacingSquared) {
  const double r = 9e-5, overlap = 2e-7, spacing = 2 * r - overlap;
  Material m;
  System s;
  s.material = m;
  s.cell.lengths = Vec3::Constant(3 * spacing);
  uint64_t id = 0;
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j)
      for (int k = 0; k < 3; ++k)
        s.particles.add(id++, Kind::grain, r, m.density, spacing * Vec3(i + 0.5, j + 0.5, k + 0.5));
  s.numerics.dt = 1e-8;
  s.numerics.skin = 1e-6;
  s.initialize();
  s.compute_forces();
  const Measurements meas = measure(s);
  const double expected = m.kn * overlap / (spacing * spacing);
  for (int a = 0; a < 3; ++a) EXPECT_NEAR(meas.stress(a, a), expected, 1e-12 * expected);
  for (int a = 0; a < 3; ++a)
    for (int b = 0; b < 3; ++b)
      if (a != b) {
        EXPECT_NEAR(meas.stress(a, b), 0.0, 1e-12 * expected);
      }
  EXPECT_DOUBLE_EQ(meas.coordination, 6.0);
  EXPECT_NEAR(meas.p, expected, 1e-12 * expected);
}

TEST(Stress, HandBuiltPairWithShearForce) {
  // One pair in a periodic box with a stored shear force: sigma = (1/V) l (x) F.
  Material m = test::undamped();
  System s;
  s.material = m;
  s.cell.lengths = Vec3::Constant(1e-3);
  const double r = 1e-4, overlap = 1e-7;
  const Vec3 n = Vec3(1, 2, 2).normalized();
  const Vec3 x1(4e-4, 4e-4, 4e-4);
  s.particles.add(0, Kind::grain, r, m.density, x1);
  s.particles.add(1, Kind::grain, r, m.density, x1 + (2 * r - overlap) * n);
  s.numerics.dt = 1e-9;
  s.numerics.skin = 1e-6;
  s.initialize();
  ASSERT_EQ(s.pairs.size(), 1u);
  ContactHistory h;
  h.active = true;
  h.normal = n;
  h.shear_force = Vec3(2, -1, 0) * 1e-4;  // perpendicular to n: (2,-1,0).(1,2,2) = 0
  s.pairs.set_history(0, h);
  s.compute_forces();
  const Measurements meas = measure(s);
  const Vec3 force = m.kn * overlap * n + h.shear_force;
  const Vec3 branch = (2 * r - overlap) * n;
  const Mat3 love = branch * force.transpose() / s.cell.volume();
  const Mat3 expected = 0.5 * (love + love.transpose());
  EXPECT_LT((meas.stress - expected).norm(), 1e-12 * expected.norm());
  EXPECT_NEAR(meas.tau, -expected(0, 2), 1e-12 * expected.norm());
}

// The dashpots' part of the stress (Measurements::p_viscous, tau_viscous): a pair found
// pressed without history approaches at a normal rate u and slides at w. Taken as held by its
// neighbours, its dashpots act on the mid-step rates: F_n^d = c_n u along n (compression
// positive) and F_s^d = -c_s w, c = 2 beta sqrt(k m_c); the viscous stress is their
// Love-Weber stress alone, whatever the springs carry.
TEST(Stress, ViscousStressIsTheDashpotForcesLoveStress) {
  Material m;
  System s;
  s.material = m;
  s.cell.lengths = Vec3::Constant(1e-3);
  const double r = 1e-4, overlap = 1e-7, u = 0.02, w = 0.03;
  const Vec3 n = Vec3(1, 2, 2).normalized();
  const Vec3 t = Vec3(2, -1, 0).normalized();  // perpendicular to n
  const Vec3 x1(4e-4, 4e-4, 4e-4);
  s.particles.add(0, Kind::grain, r, m.density, x1);
  s.particles.add(1, Kind::grain, r, m.density, x1 + (2 * r - overlap) * n, -u * n + w * t);
  s.numerics.dt = 1e-9;
  s.numerics.skin = 1e-6;
  s.initialize();
  ASSERT_EQ(s.pairs.size(), 1u);
  s.compute_forces();
  const Measurements meas = measure(s);
  const double mc = 0.5 * s.particles.mass[0];
  const double cn = 2 * m.beta_n * std::sqrt(m.kn * mc), cs = 2 * m.beta_s * std::sqrt(m.ks * mc);
  const Vec3 viscous = cn * u * n - cs * w * t;
  const Vec3 branch = (2 * r - overlap) * n;
  const Mat3 love = branch * viscous.transpose() / s.cell.volume();
  const Mat3 expected = 0.5 * (love + love.transpose());
  EXPECT_NEAR(meas.p_viscous, expected.trace() / 3, 1e-9 * expected.norm());
  EXPECT_NEAR(meas.tau_viscous, -expected(0, 2), 1e-9 * expected.norm());
  EXPECT_GT(meas.p_viscous, 0.0);           // an approaching pair's dashpot pushes
  EXPECT_LT(meas.p_viscous, 0.5 * meas.p);  // and the spring carries more here
  // Without dashpots nothing is viscous.
  System undamped = s;
  undamped.material = test::undamped();
  undamped.compute_forces();
  EXPECT_EQ(measure(undamped).p_viscous, 0.0);
}

TEST(Stress, RigidRotationOfAPrestressedClusterRotatesForcesAndStress) {
  Material m;
  System gas = test::random_periodic_gas(40, 1.0e-3, 3, 0.0, m);
  // Compress the grains towards the centre so that they touch, then shear the contacts a
  // little so that stored shear forces and rolling moments exist.
  System s = test::open_scene(m);
  const Vec3 centre = Vec3::Constant(5e-4);
  for (size_t i = 0; i < gas.particles.size(); ++i) {
    const Vec3 x = centre + 0.6 * (gas.particles.x[i] - centre);
    s.particles.add(i, Kind::grain, gas.particles.radius[i], m.density, x,
                    Vec3(0.01 * (i % 3), -0.02, 0.005 * (i % 5)), Vec3(30.0 * (i % 4), 0, -20));
  }
  s.numerics.skin = 2e-5;
  s.numerics.dt = 0.3 * critical_time_step(s);
  s.initialize();
  s.run(50);

  const Mat3 q = Eigen::AngleAxisd(0.7, Vec3(1, -2, 0.5).normalized()).toRotationMatrix();
  System r = s;
  for (size_t i = 0; i < r.particles.size(); ++i) {
    r.particles.x[i] = q * (s.particles.x[i] - centre) + centre;
    r.particles.v[i] = q * s.particles.v[i];
    r.particles.w[i] = q * s.particles.w[i];
  }
  for (size_t c = 0; c < r.pairs.size(); ++c) {
    ContactHistory h = r.pairs.history(c);
    h.shear_force = q * h.shear_force;
    h.rolling_moment = q * h.rolling_moment;
    h.normal = q * h.normal;
    r.pairs.set_history(c, h);
  }
  r.reference_positions = r.particles.x;  // the list holds the same pairs
  s.compute_forces();
  r.compute_forces();
  const Measurements before = measure(s);
  ASSERT_GT(before.grain_contacts, 10u);
  double fscale = 0;
  for (const Vec3& f : s.particles.force) fscale = std::max(fscale, f.norm());
  for (size_t i = 0; i < s.particles.size(); ++i) {
    EXPECT_LT((r.particles.force[i] - q * s.particles.force[i]).norm(), 1e-9 * fscale);
  }
  const Measurements after = measure(r);
  const Mat3 expected = q * before.stress * q.transpose();
  EXPECT_LT((after.stress - expected).norm(), 1e-9 * before.stress.norm());
}

TEST(ReferenceKernel, FastKernelMatchesPlainKernelOnARealPacking) {
  System s = test::sheared_bench_packing(10.0);
  ReferenceStepper ref(s);
  const int steps = 12;  // the plain kernel is O(N^2): 0.4 s per step here
  for (int step = 0; step < steps; ++step) {
    s.compute_forces();
    ref.step();
    s.advance();
  }
  double fscale = 0, tscale = 0;
  for (size_t i = 0; i < s.particles.size(); ++i) {
    fscale = std::max(fscale, ref.forces()[i].norm());
    tscale = std::max(tscale, ref.torques()[i].norm());
  }
  // The fast System has re-wrapped particles; compare the periodic difference.
  double worst_x = 0, worst_f = 0, worst_t = 0;
  const Cell& c = s.cell;
  for (size_t i = 0; i < s.particles.size(); ++i) {
    Vec3 d = s.particles.x[i] - ref.positions()[i];
    const int kz = static_cast<int>(std::round(d.z() / c.lengths.z()));
    d -= c.image_shift(Image(0, 0, kz));
    for (int a = 0; a < 2; ++a) d[a] -= c.lengths[a] * std::round(d[a] / c.lengths[a]);
    worst_x = std::max(worst_x, d.norm());
    worst_f = std::max(worst_f, (s.particles.force[i] - ref.forces()[i]).norm());
    worst_t = std::max(worst_t, (s.particles.torque[i] - ref.torques()[i]).norm());
  }
  EXPECT_GT(fscale, 0.0);
  EXPECT_LT(worst_x, 1e-15);  // m; grains are 1e-4 m
  EXPECT_LT(worst_f, 1e-10 * fscale);
  EXPECT_LT(worst_t, 1e-10 * tscale);
}

}  // namespace
}  // namespace dem
