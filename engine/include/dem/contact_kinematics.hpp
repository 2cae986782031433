#pragma once
// Relative motion of two touching spheres over one step (physics.md 1.2), shared by the fast
// kernel and the reference kernel.
#include <cmath>

#include "dem/contact_law.hpp"

namespace dem {

struct BodyView {
  const Vec3& x;  // position (for particle 2: of the image)
  const Vec3& v;  // mid-step velocity (for particle 2: of the image)
  const Vec3& w;  // mid-step angular velocity
  double radius;
  double inv_mass;
};

// Per-pair constants of the kinematics, computed once per neighbour rebuild.
struct PairConstants {
  double sqrt_effective_mass;  // sqrt(m1 m2 / (m1 + m2)) (sqrt(kg)), scaled masses
  double effective_radius;     // R1 R2 / (R1 + R2) (m)
};

DEM_INLINE PairConstants pair_constants(double r1, double inv_mass1, double r2, double inv_mass2) {
  return {std::sqrt(1.0 / (inv_mass1 + inv_mass2)), r1 * r2 / (r1 + r2)};
}

// Returns whether the spheres overlap. Fills `k` and the lever arms l1 = R1 - delta/2,
// l2 = R2 - delta/2 either way (apart, delta < 0: what a contact's release needs), unless the
// centres coincide.
DEM_INLINE bool contact_kinematics(const BodyView& b1, const BodyView& b2,
                                   const PairConstants& constants, double dt, ContactKinematics& k,
                                   double& l1, double& l2) {
  const Vec3 d = b2.x - b1.x;
  const double reach = b1.radius + b2.radius;
  const double dist2 = d.squaredNorm();
  if (!(dist2 > 0.0)) return false;
  const double dist = std::sqrt(dist2);
  k.normal = d * (1.0 / dist);
  k.overlap = reach - dist;
  l1 = b1.radius - 0.5 * k.overlap;
  l2 = b2.radius - 0.5 * k.overlap;
  // Contact-point velocities u_i = v_i + w_i x r_i with r1 = l1 n and r2 = -l2 n.
  const Vec3 u1 = b1.v + l1 * b1.w.cross(k.normal);
  const Vec3 u2 = b2.v - l2 * b2.w.cross(k.normal);
  const Vec3 du = u2 - u1;
  k.normal_rate = du.dot(k.normal);
  k.shear_velocity = du - k.normal_rate * k.normal;
  const Vec3 dw = b2.w - b1.w;
  k.bend_rate = dw - dw.dot(k.normal) * k.normal;
  k.mean_spin = 0.5 * (b1.w + b2.w).dot(k.normal);
  k.sqrt_effective_mass = constants.sqrt_effective_mass;
  k.effective_radius = constants.effective_radius;
  k.dt = dt;
  return dist2 < reach * reach;
}

DEM_INLINE bool contact_kinematics(const BodyView& b1, const BodyView& b2, double dt,
                                   ContactKinematics& k, double& l1, double& l2) {
  return contact_kinematics(b1, b2, pair_constants(b1.radius, b1.inv_mass, b2.radius, b2.inv_mass),
                            dt, k, l1, l2);
}

// Moments on the two bodies from the total force F on 2 and the model moment M_r on 2:
// M1 = r1 x (-F) - M_r, M2 = r2 x F + M_r.
DEM_INLINE void contact_moments(const Vec3& n, double l1, double l2, const Vec3& force,
                                const Vec3& rolling, Vec3& m1, Vec3& m2) {
  const Vec3 q = n.cross(force);
  m1 = -l1 * q - rolling;
  m2 = -l2 * q + rolling;
}

}  // namespace dem
