#pragma once
// Strain-rate control of the boundaries: the periodic cell's lateral lengths, the walls'
// separation and their simple shear (or the Lees-Edwards shear of a fully periodic cell).
#include "dem/system.hpp"

namespace dem {

struct BoundaryRates {
  Vec3 normal = Vec3::Zero();  // 1/s, extension-positive true strain rate per axis
  double shear = 0.0;          // 1/s, engineering shear rate d(gamma_zx)/dt
};

// The rates the boundaries are moving at now.
BoundaryRates current_rates(const System& s);

// Sets the boundary motion. With walls, x and y are the periodic cell and z is the wall gap:
// the top wall moves at (+gamma_dot H/2, 0, +eps_z H/2), the bottom at the opposite. Without
// walls the cell deforms (Lees-Edwards for the shear). When `affine` is set, the change of the
// homogeneous velocity field is added to every grain, so a new rate starts as uniform motion
// rather than as a wave from the boundaries.
void set_rates(System& s, const BoundaryRates& rates, bool affine);

// Engineering shear strain of the boundaries relative to a reference shear displacement
// (m): (u_top - u_bottom - reference)/H with walls, (offset - reference)/Lz without.
double shear_displacement(const System& s);
double shear_strain(const System& s, double reference_displacement);
// Height that the shear strain refers to (wall gap, or Lz).
double shear_height(const System& s);

// Stiffness of the Love stress to an affine strain from the normal springs (Pa per unit
// strain): scales the gain of a stress servo.
struct AffineStiffness {
  Vec3 normal = Vec3::Zero();  // K_ii = (1/V) sum k_n (l_i n_i)^2, to the strain along axis i
  double shear_zx = 0.0;       // K_zx = (1/V) sum k_n (l_z n_x)^2, to gamma_zx
};
AffineStiffness affine_stiffness(const System& s);

// What the dashpots add to the Love stress at once when set_rates(..., affine) changes the
// boundary rates (Pa s), before the grains relax: every dashpot acting on the relative
// velocity G l of the affine field over its branch l, the normal one on its part along n, the
// shear one on the rest. Rows and columns are xx, yy, zz and zx: response(i, j) is the change
// of sigma_i (compression-positive; sigma_zx for zx) per unit change of rate j
// (extension-positive strain rates, and gamma_zx's rate). A stress servo reads this part in
// the same control step as the rate it set, so it feeds back without delay (stress_servo.hpp).
// It bounds the response from above: the shear dashpots of sliding contacts and the normal
// ones in tension count even where dashpot_mode cuts them, and a wall contact counts with its
// whole branch, as in affine_stiffness.
struct AffineDamping {
  Eigen::Matrix4d response = Eigen::Matrix4d::Zero();
};
AffineDamping affine_damping(const System& s);

// Both in one pass over the contacts, as a stress servo reads them at every control step.
struct AffineResponse {
  AffineStiffness stiffness;
  AffineDamping damping;
};
AffineResponse affine_response(const System& s);

}  // namespace dem
