#pragma once
// The rolling-resistance linear contact law (paper Eqs 1-10), composed from small parts.
// Conventions (physics.md section 0): the normal n points from particle 1 to particle 2,
// forces and moments are those acting on particle 2, the normal force is positive in
// compression. A law without rolling resistance or without dashpots is a different
// instantiation of ContactLaw, so its kernel contains no code for the missing part.
#include <algorithm>
#include <cmath>
#include <type_traits>

#include "dem/material.hpp"
#include "dem/types.hpp"

namespace dem {

// Stored per contact between steps.
struct ContactHistory {
  Vec3 shear_force = Vec3::Zero();     // N, linear shear force F_s^l (on 2), in the contact plane
  Vec3 rolling_moment = Vec3::Zero();  // N m, rolling moment M_r (on 2), perpendicular to n
  Vec3 normal = Vec3::Zero();          // unit normal at the last active step
  // N s: m_c r + dt F_n, the pair's relative normal momentum at the next half step had only
  // this contact's normal force F_n acted on it (r: the normal rate; kept by damped laws
  // only). What the pair's momentum then really is, less this, is what the other forces did:
  // the normal dashpot's rate prediction uses it.
  double own_momentum = 0.0;
  bool active = false;        // overlapping at the last evaluation
  bool slip = false;          // shear trial exceeded the slider limit last step
  bool rolling_slip = false;  // rolling trial exceeded its slider limit last step
};

// What the kinematics of one step give the law.
struct ContactKinematics {
  Vec3 normal;                 // n, unit, from 1 to 2
  double overlap;              // delta > 0 when touching, < 0 when apart (m)
  double normal_rate;          // relative normal velocity, > 0 when separating (m/s)
  Vec3 shear_velocity;         // relative tangential velocity of the contact point (m/s)
  Vec3 bend_rate;              // relative angular velocity without its twist part (rad/s)
  double mean_spin;            // (w1 + w2) . n / 2, the spin that twirls the contact frame (rad/s)
  double sqrt_effective_mass;  // sqrt(m_c) (sqrt(kg)): the dashpots scale with it
  double effective_radius;     // R-bar (m)
  double dt;                   // s
};

// Energy one contact turned into heat during one step (J), when the caller asks for it.
struct ContactDissipation {
  double slip = 0.0;          // Coulomb slider
  double rolling_slip = 0.0;  // rolling slider
  double damping = 0.0;       // normal and shear dashpots
};

struct ContactResult {
  Vec3 force;            // total force on 2 (N): the law's, plus the step boundary's impulse
  Vec3 rolling_moment;   // model moment on 2 (N m)
  double normal_spring;  // F_n^l (N)
};

#define DEM_INLINE inline __attribute__((always_inline))

// The rotation that carries vectors stored in the plane of n_old into the plane of n_new as if
// glued to the pair: the tilt n_old -> n_new, then the twirl by phi about n_new. Built once per
// contact and step, applied to the shear force and the rolling moment.
class FrameTransport {
 public:
  DEM_INLINE FrameTransport(const Vec3& n_old, const Vec3& n_new, double phi)
      : n_(n_new), cos_tilt_(n_old.dot(n_new)), axis_(n_old.cross(n_new)) {
    // Rodrigues' formula without trigonometric functions: axis*sin = n_old x n_new,
    // cos = n_old . n_new; singular only for a reversed normal, where nothing sensible exists.
    tilt_ = cos_tilt_ > -0.999999;
    axis_scale_ = tilt_ ? 1.0 / (1.0 + cos_tilt_) : 0.0;
    // Cayley form of the rotation about n_new: orthogonal to round-off at any angle and equal
    // to the rotation by phi up to O(phi^3) (phi ~ 1e-6 per step here).
    const double t = 0.5 * phi;
    const double inv = 1.0 / (1.0 + t * t);
    cos_twirl_ = (1.0 - t * t) * inv;
    sin_twirl_ = 2.0 * t * inv;
  }
  DEM_INLINE Vec3 apply(const Vec3& v) const {
    Vec3 r =
        tilt_ ? Vec3(v * cos_tilt_ + axis_.cross(v) + axis_ * (axis_.dot(v) * axis_scale_)) : v;
    r = r * cos_twirl_ + n_.cross(r) * sin_twirl_ + n_ * (n_.dot(r) * (1.0 - cos_twirl_));
    return r - n_ * n_.dot(r);
  }

 private:
  Vec3 n_;
  double cos_tilt_;
  Vec3 axis_;
  bool tilt_;
  double axis_scale_, cos_twirl_, sin_twirl_;
};

inline Vec3 transport_to_plane(const Vec3& v, const Vec3& n_old, const Vec3& n_new, double phi) {
  return FrameTransport(n_old, n_new, phi).apply(v);
}

// --- Parts -----------------------------------------------------------------------------

struct LinearNormalSpring {
  double kn;
  double force(double overlap) const { return kn * overlap; }
};

struct NormalDashpot {
  double coefficient;  // 2 beta_n sqrt(k_n) (sqrt(N kg/m)): times sqrt(m_c) gives c_n
  bool no_tension;
  // The normal rate at the step's own time level, where the positions are, for a dashpot
  // that acts on the mid-step rate would act on a rate half a step old: in a collision
  // resolved by 10-20 steps that dissipates up to 30 % too much (docs/reliability.md). The
  // estimate is the mid-step rate r plus half a step of acceleration, in two parts:
  //  - what the other contacts did, taken from the last step: the pair's momentum now, less
  //    the momentum its own force alone would have given (ContactHistory::own_momentum);
  //  - what this contact's own force does now, its dashpot implicit (centred, as the
  //    trapezoidal rule: stable at any step for a lone pair).
  // So m_c r_c = m_c r + (m_c r - own_momentum)/2 + dt (F_known - c r_c)/2, with F_known the
  // spring and boundary forces. At rest r_c is zero, for a lone pair it is the centred rate
  // (r_{n-1/2} + r_{n+1/2})/2, and wherever the motion is smooth it is r to O(dt^2). In
  // momentum units it needs one division.
  // `momentum` is m_c r.
  DEM_INLINE double centred_rate(double momentum, double own_momentum, double known_force,
                                 double sqrt_mass, double dt) const {
    return (momentum + 0.5 * (momentum - own_momentum) + 0.5 * dt * known_force) /
           (sqrt_mass * (sqrt_mass + 0.5 * dt * coefficient));
  }
  // Dashpot force on 2 along n at the centred rate.
  DEM_INLINE double force(double centred_rate, double sqrt_mass) const {
    return -coefficient * sqrt_mass * centred_rate;
  }
};

struct NoNormalDashpot {
  static constexpr double coefficient = 0.0;
  static constexpr bool no_tension = false;
  DEM_INLINE double centred_rate(double, double, double, double, double) const { return 0.0; }
  DEM_INLINE double force(double, double) const { return 0.0; }
};

// Shrinks `value` onto the ball of radius `limit` when the trial leaves it; returns true then.
// With Track, adds the energy the slider turned into heat: the mean force over the step times
// the plastic increment (value_new - trial)/stiffness, which is zero for an elastic step.
template <bool Track>
DEM_INLINE bool slide_onto_limit(Vec3& value, const Vec3& trial, double limit, double stiffness,
                                 double& dissipated) {
  const double trial2 = trial.squaredNorm();
  if (trial2 > limit * limit) {
    const double mag = std::sqrt(trial2);
    const double scale = (mag > 0.0) ? limit / mag : 0.0;
    const Vec3 capped = trial * scale;
    if constexpr (Track)
      dissipated += 0.5 * (1.0 - scale) * (value + capped).dot(trial) / stiffness;
    value = capped;
    return true;
  }
  value = trial;
  return false;
}

// Incremental shear spring with a Coulomb slider on the linear normal force only.
struct CoulombShearSpring {
  double ks;
  double mu;
  // Updates the stored force in place; returns true when sliding.
  template <bool Track = false>
  DEM_INLINE bool update(Vec3& shear_force, const Vec3& shear_increment, double normal_spring,
                         double& dissipated) const {
    return slide_onto_limit<Track>(shear_force, shear_force - ks * shear_increment,
                                   mu * normal_spring, ks, dissipated);
  }
  bool update(Vec3& shear_force, const Vec3& shear_increment, double normal_spring) const {
    double unused = 0.0;
    return update<false>(shear_force, shear_increment, normal_spring, unused);
  }
};

struct ShearDashpot {
  double coefficient;  // 2 beta_s sqrt(k_s)
  bool slip_cut;
  DEM_INLINE Vec3 force(const Vec3& shear_velocity, double sqrt_mass, bool slipping) const {
    if (slip_cut && slipping) return Vec3::Zero();
    return (-coefficient * sqrt_mass) * shear_velocity;
  }
};

struct NoShearDashpot {
  DEM_INLINE Vec3 force(const Vec3&, double, bool) const { return Vec3::Zero(); }
};

// Rotational spring k_r = k_s R^2 on the bend rotation, slider mu_r R F_n^l.
struct RollingSpring {
  double ks;
  double mu_r;
  template <bool Track = false>
  DEM_INLINE bool update(Vec3& moment, const Vec3& bend_increment, double radius,
                         double normal_spring, double& dissipated) const {
    const double kr = ks * radius * radius;
    return slide_onto_limit<Track>(moment, moment - kr * bend_increment,
                                   mu_r * radius * normal_spring, kr, dissipated);
  }
};

struct NoRollingSpring {
  template <bool Track = false>
  DEM_INLINE bool update(Vec3& moment, const Vec3&, double, double, double&) const {
    moment.setZero();
    return false;
  }
};

// --- Composition -------------------------------------------------------------------------

template <class NormalDamping, class ShearDamping, class Rolling>
struct ContactLaw {
  static constexpr bool has_rolling = !std::is_same_v<Rolling, NoRollingSpring>;
  static constexpr bool has_dashpots = !std::is_same_v<NormalDamping, NoNormalDashpot>;

  LinearNormalSpring normal;
  NormalDamping normal_damping;
  CoulombShearSpring shear;
  ShearDamping shear_damping;
  Rolling rolling;

  // The step boundary. The leap-frog samples the normal force once a step, as if it acted
  // from half a step before to half a step after; a contact that starts or ends inside a step
  // breaks that, and at 10-20 steps a collision the spring's impulse is then off by up to 3 %
  // of the momentum change, the dashpot's (which jumps at contact) by far more. This is the
  // force (N, along n) that puts the impulse right for a pair crossing the boundary at a
  // steady rate: delta_half is the overlap at the edge of the sampling step's share of time
  // (half a step before it), speed_dt > 0 the step's normal travel |dn| (the rate of approach
  // or separation times dt). Between that edge and the contact's own start or end the spring
  // gives k delta_half^2 / (2 speed) and the dashpot c delta_half (a dashpot's impulse over any
  // time is c times the overlap's change); the sign of delta_half says whether the edge lies
  // inside the contact or outside it. The dashpot part is returned separately, `into` = +1
  // entering and -1 leaving.
  DEM_INLINE double boundary_spring(double delta_half, double speed_dt) const {
    return 0.5 * normal.kn * delta_half * delta_half / speed_dt;
  }
  DEM_INLINE double boundary_dashpot(double delta_half, double sqrt_mass, double dt,
                                     double into) const {
    return into * normal_damping.coefficient * sqrt_mass * delta_half / dt;
  }

  // One step of an overlapping contact (PFC order, physics.md 1.4). `h` carries the stored
  // state in and out; with Track, `d` gains the energy dissipated in this step.
  template <bool Track = false>
  DEM_INLINE ContactResult evaluate(const ContactKinematics& k, ContactHistory& h,
                                    ContactDissipation& d) const {
    const double dn = k.normal_rate * k.dt;  // normal increment (> 0 separating)
    const double fn_spring = normal.force(k.overlap);
    double activation = 1.0;  // fraction of the step spent in overlap
    double fn_boundary = 0.0, fn_boundary_damp = 0.0;
    // m_c r, the pair's relative normal momentum at the mid-step rate (damped laws).
    const double momentum = k.sqrt_effective_mass * k.sqrt_effective_mass * k.normal_rate;
    double own_momentum = h.own_momentum;
    if (!h.active) {
      h.shear_force.setZero();
      h.rolling_moment.setZero();
      if (dn < 0.0) activation = std::min(1.0, k.overlap / (-dn));
      if (dn < 0.0 && k.overlap <= -dn) {
        // It began within this step: an impact, on which nothing else is known to act.
        const double delta_half = k.overlap + 0.5 * dn;
        fn_boundary = boundary_spring(delta_half, -dn);
        if constexpr (has_dashpots)
          fn_boundary_damp = boundary_dashpot(delta_half, k.sqrt_effective_mass, k.dt, 1.0);
        own_momentum = momentum;
      } else if constexpr (has_dashpots) {
        // Found pressed (a packing read without history): taken as held by its neighbours,
        // so that the dashpot acts on the mid-step rate.
        const double c = normal_damping.coefficient * k.sqrt_effective_mass;
        own_momentum = momentum + k.dt * (fn_spring - c * k.normal_rate);
      }
    } else {
      const FrameTransport transport(h.normal, k.normal, k.mean_spin * k.dt);
      h.shear_force = transport.apply(h.shear_force);
      if constexpr (has_rolling) h.rolling_moment = transport.apply(h.rolling_moment);
    }
    h.slip = shear.template update<Track>(h.shear_force, k.shear_velocity * (activation * k.dt),
                                          fn_spring, d.slip);
    h.rolling_slip = rolling.template update<Track>(h.rolling_moment, k.bend_rate * k.dt,
                                                    k.effective_radius, fn_spring, d.rolling_slip);
    const double fn_known = fn_spring + fn_boundary + fn_boundary_damp;
    const double centred =
        normal_damping.centred_rate(momentum, own_momentum, fn_known, k.sqrt_effective_mass, k.dt);
    double fn_damp = normal_damping.force(centred, k.sqrt_effective_mass);
    if (normal_damping.no_tension && fn_known + fn_damp < 0.0) fn_damp = -fn_known;
    const Vec3 fs_damp = shear_damping.force(k.shear_velocity, k.sqrt_effective_mass, h.slip);
    const double fn_total = fn_known + fn_damp;
    // The dashpots' work at the velocities the force was computed from, half a step old. Over
    // the step the particles' velocities move on by half their accelerations times dt, and
    // the ledger's other half comes from those (System::compute_forces_with): a contact's own
    // estimate of it (the centred rate) leaves out what the particles' other contacts do.
    if constexpr (Track && has_dashpots)
      d.damping -=
          ((fn_damp + fn_boundary_damp) * k.normal_rate + fs_damp.dot(k.shear_velocity)) * k.dt;
    if constexpr (has_dashpots) h.own_momentum = momentum + k.dt * fn_total;
    h.normal = k.normal;
    h.active = true;
    return {fn_total * k.normal + h.shear_force + fs_damp, h.rolling_moment, fn_spring};
  }
  ContactResult evaluate(const ContactKinematics& k, ContactHistory& h) const {
    ContactDissipation unused;
    return evaluate<false>(k, h, unused);
  }

  // The step on which a contact is found apart (k.overlap <= 0, h active): the impulse its
  // last sampled step did not account for (see boundary_spring), as a force on 2, and the end
  // of its history. Nothing when the linear estimate says it ended before the last step
  // (an overlap lost to a jump, not a separation within one step).
  template <bool Track = false>
  DEM_INLINE Vec3 release(const ContactKinematics& k, ContactHistory& h,
                          ContactDissipation& d) const {
    const double dn = k.normal_rate * k.dt;
    double fn = 0.0;
    if (dn > 0.0 && -k.overlap <= dn) {
      const double delta_half = k.overlap + 0.5 * dn;
      const double spring = boundary_spring(delta_half, dn);
      double damp = 0.0;
      if constexpr (has_dashpots) {
        damp = boundary_dashpot(delta_half, k.sqrt_effective_mass, k.dt, -1.0);
        if (normal_damping.no_tension && spring + damp < 0.0) damp = -spring;
        if constexpr (Track) d.damping -= damp * k.normal_rate * k.dt;
      }
      fn = spring + damp;
    }
    h = ContactHistory{};
    return fn * k.normal;
  }
  Vec3 release(const ContactKinematics& k, ContactHistory& h) const {
    ContactDissipation unused;
    return release<false>(k, h, unused);
  }
};

using FullLaw = ContactLaw<NormalDashpot, ShearDashpot, RollingSpring>;
using UndampedLaw = ContactLaw<NoNormalDashpot, NoShearDashpot, RollingSpring>;
using NoRollingLaw = ContactLaw<NormalDashpot, ShearDashpot, NoRollingSpring>;
using UndampedNoRollingLaw = ContactLaw<NoNormalDashpot, NoShearDashpot, NoRollingSpring>;

template <class Law>
Law make_law(const Material& m) {
  Law law{};
  law.normal = {m.kn};
  law.shear = {m.ks, m.mu};
  if constexpr (Law::has_dashpots) {
    law.normal_damping = {2.0 * m.beta_n * std::sqrt(m.kn), limits_tension(m.dashpot_mode)};
    law.shear_damping = {2.0 * m.beta_s * std::sqrt(m.ks),
                         cuts_shear_dashpot_while_sliding(m.dashpot_mode)};
  }
  if constexpr (Law::has_rolling) law.rolling = {m.ks, m.mu_r};
  return law;
}

// Calls f(law) with the cheapest instantiation that the material needs.
template <class F>
decltype(auto) with_law(const Material& m, F&& f) {
  const bool damped = m.has_dashpots();
  const bool rolling = m.has_rolling();
  if (damped && rolling) return f(make_law<FullLaw>(m));
  if (damped) return f(make_law<NoRollingLaw>(m));
  if (rolling) return f(make_law<UndampedLaw>(m));
  return f(make_law<UndampedNoRollingLaw>(m));
}

}  // namespace dem
