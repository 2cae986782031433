// Oracles for the contact law on its own: one contact driven by a hand-written integrator
// over the few degrees of freedom each oracle needs (physics.md section 6).
#include <gtest/gtest.h>

#include <cmath>
#include <numbers>

#include <Eigen/Geometry>

#include "dem/contact_kinematics.hpp"
#include "dem/contact_law.hpp"
#include "dem/particles.hpp"

namespace dem {
namespace {

constexpr double pi = std::numbers::pi;

// Sphere 1 fixed at the origin; sphere 2 above it along +z with a prescribed overlap. The
// normal coordinate of sphere 2 is held; its tangential position and both spins may move.
struct HeldContact {
  double radius = 9e-5;
  double overlap = 1e-7;
  double mass, inertia;
  Vec3 x2, v2 = Vec3::Zero(), w1 = Vec3::Zero(), w2 = Vec3::Zero();
  ContactHistory history;
  bool translation_free = true, rotation_free = false, spin1_free = false;
  ContactResult last{Vec3::Zero(), Vec3::Zero(), 0.0};
  Vec3 m1 = Vec3::Zero(), m2 = Vec3::Zero();

  // A small overlap keeps the geometric stiffness -F_n/D of the tilting normal negligible
  // (at 1e-7 m it shifts the slow rolling mode by 0.3 %).
  explicit HeldContact(const Material& m, double held_overlap = 1e-7) : overlap(held_overlap) {
    mass = sphere_mass(radius, m.density);
    inertia = sphere_inertia(radius, mass);
    x2 = Vec3(0, 0, 2 * radius - overlap);
  }

  template <class Law>
  void step(const Law& law, double dt, double inv_mass1 = 0.0) {
    const Vec3 x1 = Vec3::Zero(), v1 = Vec3::Zero();
    ContactKinematics k;
    double l1, l2;
    ASSERT_TRUE(contact_kinematics({x1, v1, w1, radius, inv_mass1},
                                   {x2, v2, w2, radius, 1.0 / mass}, dt, k, l1, l2));
    last = law.evaluate(k, history);
    contact_moments(k.normal, l1, l2, last.force, last.rolling_moment, m1, m2);
    if (translation_free) {
      Vec3 a = last.force / mass;
      a.z() = 0.0;  // the normal coordinate is held
      v2 += a * dt;
    }
    if (rotation_free) w2 += m2 / inertia * dt;
    if (spin1_free) w1 += m1 / inertia * dt;
    x2 += v2 * dt;
  }
};

// Period from successive upward zero crossings of a signal sampled every dt.
template <class Signal>
double measured_period(Signal&& next, double dt, int steps) {
  double prev = next(), first = -1, last = -1;
  int crossings = 0;
  for (int s = 1; s < steps; ++s) {
    const double cur = next();
    if (prev < 0 && cur >= 0) {
      const double t = (s - 1 + (-prev) / (cur - prev)) * dt;
      if (first < 0) first = t;
      last = t;
      ++crossings;
    }
    prev = cur;
  }
  return (last - first) / (crossings - 1);
}

Material stiff_friction(Material m = {}) {
  m.beta_n = m.beta_s = 0.0;
  m.mu = 1e6;
  return m;
}

TEST(TangentialOscillation, RotationLockedHasOmegaSqrtKsOverM) {
  const Material m = stiff_friction([] {
    Material x;
    x.mu_r = 0;
    return x;
  }());
  HeldContact c(m, 1e-10);
  const auto law = make_law<UndampedNoRollingLaw>(m);
  const double omega = std::sqrt(m.ks / c.mass);
  const double dt = 2 * pi / omega / 400;
  c.v2.x() = 1e-4;
  const double period = measured_period(
      [&] {
        c.step(law, dt);
        return c.v2.x();
      },
      dt, 4000);
  // Leap-frog shifts the frequency by O((omega dt)^2) ~ 2.5e-4.
  EXPECT_NEAR(period, 2 * pi / omega, 1e-3 * 2 * pi / omega);
}

TEST(TangentialOscillation, RotationFreeWithoutRollingCouplesLever) {
  const Material m = stiff_friction([] {
    Material x;
    x.mu_r = 0;
    return x;
  }());
  HeldContact c(m, 1e-10);
  c.rotation_free = true;
  const auto law = make_law<UndampedNoRollingLaw>(m);
  const double lever = c.radius - 0.5 * c.overlap;
  const double omega = std::sqrt(m.ks * (1.0 / c.mass + lever * lever / c.inertia));
  const double dt = 2 * pi / omega / 400;
  c.v2.x() = 1e-4;
  // The contact-point slip oscillates; v itself carries a drift (free rolling).
  const double period = measured_period(
      [&] {
        c.step(law, dt);
        return c.history.shear_force.x();
      },
      dt, 4000);
  EXPECT_NEAR(period, 2 * pi / omega, 1e-3 * 2 * pi / omega);
}

TEST(TangentialOscillation, RotationFreeWithRollingSpringSolvesQuartic) {
  Material m = stiff_friction();
  m.mu_r = 1e6;  // rolling slider never reached
  HeldContact c(m, 1e-10);
  c.rotation_free = true;
  const auto law = make_law<UndampedLaw>(m);
  const double lever = c.radius - 0.5 * c.overlap;
  const double rbar = c.radius / 2;
  const double kr = m.ks * rbar * rbar;
  // m I w^4 - [ks I + m (ks l^2 + kr)] w^2 + ks kr = 0: two normal modes.
  const double a = c.mass * c.inertia;
  const double b = m.ks * c.inertia + c.mass * (m.ks * lever * lever + kr);
  const double disc = std::sqrt(b * b - 4 * a * m.ks * kr);
  const double w_fast = std::sqrt((b + disc) / (2 * a));
  const double w_slow = std::sqrt((b - disc) / (2 * a));
  // Excite the slow mode alone: its eigenvector (x, theta) satisfies
  // (ks - m w^2) x + ks l theta = 0 (sign from the lever convention checked by the result).
  const double dt = 2 * pi / w_fast / 400;
  const double ratio = -(m.ks - c.mass * w_slow * w_slow) / (m.ks * lever);
  c.v2.x() = 1e-4;
  c.w2.y() = -1e-4 * ratio;
  // The springs are incremental: the first evaluation adds the step's increment. Pre-load
  // them with its opposite so that the modal initial condition starts from zero strain.
  c.history.active = true;
  c.history.normal = Vec3(0, 0, 1);
  c.history.shear_force = Vec3(m.ks * (c.v2.x() - lever * c.w2.y()) * dt, 0, 0);
  c.history.rolling_moment = Vec3(0, kr * c.w2.y() * dt, 0);
  double period = measured_period(
      [&] {
        c.step(law, dt);
        return c.v2.x();
      },
      dt, 40000);
  EXPECT_NEAR(period, 2 * pi / w_slow, 1e-3 * 2 * pi / w_slow);
}

TEST(ShearSlider, SticksBelowAndSlidesExactlyAtCoulombLimit) {
  Material m;
  m.beta_n = m.beta_s = 0.0;
  m.mu_r = 0;
  HeldContact c(m);
  const auto law = make_law<UndampedNoRollingLaw>(m);
  const double dt = 1e-8;
  const double fn = m.kn * c.overlap;
  const double limit = m.mu * fn;
  // Drive the tangential displacement slowly: the spring force is -ks u until it reaches the
  // limit, then stays exactly at mu F_n.
  c.translation_free = false;
  c.v2.x() = 1e-4;  // m/s imposed, 1e-12 m per step
  bool slipped = false;
  double slip_onset_force = 0;
  for (int s = 0; s < 200000 && !slipped; ++s) {
    c.step(law, dt);
    const double fs = c.history.shear_force.norm();
    // The overlap changes by ~1e-4 relative as sphere 2 slides over sphere 1: compare with
    // the current linear normal force.
    const double limit_now = m.mu * c.last.normal_spring;
    if (c.history.slip) {
      slipped = true;
      slip_onset_force = fs;
      EXPECT_NEAR(slip_onset_force, limit_now, 1e-12 * limit_now);
    } else {
      EXPECT_LE(fs, limit_now);
      // Elastic stick: the force is ks times the displacement so far (within one step).
      EXPECT_NEAR(fs, m.ks * c.x2.x(), m.ks * c.v2.x() * dt * 1.01);
    }
  }
  ASSERT_TRUE(slipped);
  EXPECT_NEAR(slip_onset_force, limit, 1e-3 * limit);
  // While sliding, the stored force stays at the limit and points against the motion.
  for (int s = 0; s < 1000; ++s) c.step(law, dt);
  EXPECT_TRUE(c.history.slip);
  EXPECT_NEAR(c.history.shear_force.norm(), m.mu * c.last.normal_spring, 1e-12 * limit);
  EXPECT_LT(c.history.shear_force.x(), 0.0);
}

TEST(ShearSlider, ModeZeroDashpotAddsToSlidingForce) {
  Material m;
  m.mu_r = 0;
  HeldContact c(m);
  c.translation_free = false;
  c.v2.x() = 1e-3;
  const auto law = make_law<NoRollingLaw>(m);
  for (int s = 0; s < 20000; ++s) c.step(law, 1e-8);
  ASSERT_TRUE(c.history.slip);
  const double m_c = c.mass;  // sphere 1 is fixed: infinite mass
  const double dashpot = 2 * m.beta_s * std::sqrt(m_c * m.ks) * c.v2.x();
  const double expected = m.mu * m.kn * c.overlap + dashpot;
  const Vec3 n = c.history.normal;
  const Vec3 tangential = c.last.force - c.last.force.dot(n) * n;
  const double expected_now = m.mu * c.last.normal_spring + dashpot;
  EXPECT_NEAR(tangential.norm(), expected_now, 1e-8 * expected);
  EXPECT_GT(tangential.norm(), m.mu * c.last.normal_spring);
  EXPECT_NEAR(expected_now, expected, 2e-3 * expected);
}

TEST(RollingSpring, CounterRotatingPairHasBendingPeriod) {
  // Two equal spheres with fixed centres and opposite spins perpendicular to n: no slip at
  // the contact point, pure bending, T = 2 pi sqrt(I / (2 kr)) = 2 pi sqrt(4 m / (5 ks)).
  Material m = stiff_friction();
  m.mu_r = 1e6;
  HeldContact c(m);
  c.radius = 9e-5;
  c.translation_free = false;
  c.rotation_free = true;
  c.spin1_free = true;
  c.overlap = 1e-12;  // lever = R, so the two contact points move together
  c.x2 = Vec3(0, 0, 2 * c.radius - c.overlap);
  c.mass = sphere_mass(c.radius, m.density);
  c.inertia = sphere_inertia(c.radius, c.mass);
  const auto law = make_law<UndampedLaw>(m);
  const double period_theory = 2 * pi * std::sqrt(4 * c.mass / (5 * m.ks));
  const double dt = period_theory / 500;
  c.w1.x() = 1.0;
  c.w2.x() = -1.0;
  const double period = measured_period(
      [&] {
        c.step(law, dt);
        return c.w2.x();
      },
      dt, 10000);
  EXPECT_NEAR(period, period_theory, 2e-3 * period_theory);
  EXPECT_NEAR(period_theory, 3.94e-6, 0.01e-6);  // the value in physics.md for d = 0.18 mm
  // Pure bending: the shear spring saw no slip at the contact point.
  EXPECT_LT(c.history.shear_force.norm(), 1e-9 * m.kn * c.radius);
}

TEST(RollingSpring, MomentCappedAtMuRRbarFn) {
  Material m = stiff_friction();
  m.mu_r = 0.25;
  HeldContact c(m);
  c.translation_free = false;
  c.w2.x() = 10.0;  // monotonic imposed relative rotation
  const auto law = make_law<UndampedLaw>(m);
  const double cap = m.mu_r * (c.radius / 2) * m.kn * c.overlap;
  double max_moment = 0;
  for (int s = 0; s < 20000; ++s) {
    c.step(law, 1e-8);
    max_moment = std::max(max_moment, c.history.rolling_moment.norm());
  }
  EXPECT_TRUE(c.history.rolling_slip);
  EXPECT_LE(max_moment, cap * (1 + 1e-12));
  EXPECT_NEAR(c.history.rolling_moment.norm(), cap, 1e-12 * cap);
}

TEST(RollingSpring, PureTwistGivesNoMoment) {
  Material m = stiff_friction();
  HeldContact c(m);
  c.translation_free = false;
  c.w2.z() = 50.0;  // spin about the normal only
  const auto law = make_law<UndampedLaw>(m);
  for (int s = 0; s < 1000; ++s) c.step(law, 1e-8);
  EXPECT_EQ(c.history.rolling_moment.norm(), 0.0);
  EXPECT_FALSE(c.history.rolling_slip);
}

// The stored shear force and rolling moment are transported with the pair: spinning a
// pre-loaded pair rigidly (about n: twirl; about an axis in the plane: tilt) keeps their
// magnitude and turns them with the pair. Kinematics are prescribed (no relative motion), so
// only the transport is under test.
TEST(Transport, RigidRotationKeepsMagnitudeAndFollowsThePair) {
  Material m = stiff_friction();
  m.mu_r = 1e6;
  const auto law = make_law<UndampedLaw>(m);
  const double r = 9e-5, overlap = 1e-7, dt = 1e-8;
  const int steps = 10000;
  for (const Vec3& axis : {Vec3(0, 0, 1), Vec3(1, 0, 0), Vec3(1, 1, 1).normalized()}) {
    const double spin = 2e3;  // rad/s: 2e-5 rad per step, 0.2 rad in total
    ContactHistory h;
    h.active = true;
    h.normal = Vec3(0, 0, 1);
    h.shear_force = Vec3(3e-4, -1e-4, 0);
    h.rolling_moment = Vec3(0, 2e-9, 0);
    const Vec3 fs0 = h.shear_force, mr0 = h.rolling_moment;
    for (int s = 1; s <= steps; ++s) {
      const Eigen::AngleAxisd rot(spin * s * dt, axis);
      ContactKinematics k;
      k.normal = rot * Vec3(0, 0, 1);
      k.overlap = overlap;
      k.normal_rate = 0;
      k.shear_velocity = Vec3::Zero();
      k.bend_rate = Vec3::Zero();
      k.mean_spin = spin * axis.dot(k.normal);
      k.sqrt_effective_mass = 1e-4;  // m_c = 1e-8 kg
      k.effective_radius = r / 2;
      k.dt = dt;
      law.evaluate(k, h);
    }
    const Eigen::AngleAxisd total(spin * steps * dt, axis);
    EXPECT_NEAR(h.shear_force.norm(), fs0.norm(), 1e-12 * fs0.norm()) << axis.transpose();
    EXPECT_NEAR(h.rolling_moment.norm(), mr0.norm(), 1e-12 * mr0.norm()) << axis.transpose();
    // Tilt then twirl matches the rigid rotation to O((spin dt)^2) per step.
    EXPECT_LT((h.shear_force - total * fs0).norm(), 1e-5 * fs0.norm()) << axis.transpose();
    EXPECT_LT((h.rolling_moment - total * mr0).norm(), 1e-5 * mr0.norm()) << axis.transpose();
  }
}

TEST(Transport, ExactRotationBetweenPlanes) {
  const Vec3 n_old(0, 0, 1), n_new = Vec3(0.3, -0.2, 1).normalized();
  const Vec3 v(1.5, 0.7, 0);
  const Vec3 out = transport_to_plane(v, n_old, n_new, 0.0);
  EXPECT_NEAR(out.norm(), v.norm(), 1e-14);
  EXPECT_NEAR(out.dot(n_new), 0.0, 1e-14);
  const Eigen::Quaterniond q = Eigen::Quaterniond::FromTwoVectors(n_old, n_new);
  EXPECT_LT((out - q * v).norm(), 1e-14);
}

}  // namespace
}  // namespace dem
