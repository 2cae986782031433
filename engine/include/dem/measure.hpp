#pragma once
// Measurements of a state, computed on demand (sampling steps only). They read the forces of
// the last compute_forces() and never change the state.
#include "dem/system.hpp"

namespace dem {

struct Measurements {
  // Love-Weber stress over the grains, symmetric part, compression-positive (Pa).
  Mat3 stress = Mat3::Zero();
  double p = 0.0;    // Pa, mean effective stress (sxx + syy + szz)/3
  double tau = 0.0;  // Pa, shear stress tau_zx = -stress(x,z): > 0 when resisting +gamma
  // Pa, the part of p and tau that the dashpots carry (viscous_stress): what is left of each
  // active contact's force without its springs.
  double p_viscous = 0.0;
  double tau_viscous = 0.0;
  double wall_sigma_zz = 0.0;  // Pa, from the wall forces (walls only)
  double wall_tau = 0.0;       // Pa, from the wall forces (walls only)
  double void_ratio = 0.0;
  size_t grains = 0;
  size_t grain_contacts = 0;             // active grain-grain contacts (F_n^l > 0)
  size_t wall_contacts = 0;              // active grain-pebble contacts
  double coordination = 0.0;             // 2 C_gg / N_grains
  double coordination_with_walls = 0.0;  // (2 C_gg + C_gw) / N_grains
  double mechanical_coordination = 0.0;  // (2C - N1)/(N - N0 - N1), rattlers removed
  size_t rattlers = 0;                   // grains with fewer than two contacts
  double sliding_fraction = 0.0;         // P_s: share of grain-grain contacts with slip flag
  double rolling_fraction = 0.0;         // P_r: share with rolling-slip flag
  double sliding_fraction_tol = 0.0;     // |F_s| >= (1 - 1e-6) mu F_n^l
  double rolling_fraction_tol = 0.0;     // |M_r| >= (1 - 1e-6) mu_r R F_n^l
  double kinetic_energy = 0.0;         // J, translational + rotational at full step (scaled masses)
  double strain_energy = 0.0;          // J, stored in normal, shear and rolling springs
  double max_overlap_ratio = 0.0;      // max overlap / smaller radius
  double mean_unbalanced_ratio = 0.0;  // mean |F_net| over grains / mean contact force
};

Measurements measure(const System& s);

// The kinetic and strain energy of Measurements (J), summed in the same order, without the
// rest of measure(): cheap enough for a stability check every few steps.
struct MechanicalEnergy {
  double kinetic = 0.0;  // J, translational + rotational at full step (scaled masses)
  double strain = 0.0;   // J, F_n^2/(2 k_n) + |F_s|^2/(2 k_s) + |M_r|^2/(2 k_r), k_r = k_s Rbar^2
};
MechanicalEnergy mechanical_energy(const System& s);

// Inertial number I = gamma_dot d_mean sqrt(rho_scaled / p), with p floored at p_floor (Pa).
double inertial_number(double strain_rate, double mean_diameter, double density, double p,
                       double p_floor = 1e3);

double mean_grain_diameter(const Particles& p);

}  // namespace dem

namespace dem {
// Only the Love-Weber stress (symmetric, compression-positive, Pa): cheap enough for a servo
// that reads it every few steps.
Mat3 love_stress(const System& s);
// The same of the dashpot forces only: each active contact's force less its springs' parts
// (F_n^l n and F_s). On the step a contact begins it also holds the step-boundary impulse's
// force (docs/design.md, "Collisions at the production step"); released pairs are not active.
Mat3 viscous_stress(const System& s);
}  // namespace dem
