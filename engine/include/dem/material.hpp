#pragma once
// Coefficients of the rolling-resistance linear contact law (paper Eqs 1-10, Table 1).
#include <string>

namespace dem {

// How the dashpots are limited (PFC dp_mode): 0 = always on (PFC default);
// 1 = total normal force may not become tensile; 2 = shear dashpot off while sliding; 3 = both.
enum class DashpotMode : int { full = 0, no_tension = 1, slip_cut = 2, no_tension_slip_cut = 3 };
// Whether an integer read from a file names a DashpotMode.
constexpr bool is_dashpot_mode(long long value) {
  return value >= 0 && value <= 3;
}
// Whether the normal dashpot may not make the total normal force tensile (modes 1 and 3).
constexpr bool limits_tension(DashpotMode m) {
  return m == DashpotMode::no_tension || m == DashpotMode::no_tension_slip_cut;
}
// Whether the shear dashpot is off while the contact slides (modes 2 and 3).
constexpr bool cuts_shear_dashpot_while_sliding(DashpotMode m) {
  return m == DashpotMode::slip_cut || m == DashpotMode::no_tension_slip_cut;
}

struct Material {
  double density = 2656.0;  // kg/m^3
  double kn = 3.3e4;        // N/m, normal stiffness
  double ks = 1.65e4;       // N/m, shear stiffness
  double mu = 0.36;         // sliding friction coefficient
  double mu_r = 0.25;       // rolling friction coefficient (0 switches rolling resistance off)
  double beta_n = 0.45;     // normal critical damping ratio
  double beta_s = 0.45;     // shear critical damping ratio
  DashpotMode dashpot_mode = DashpotMode::full;

  bool has_rolling() const { return mu_r > 0.0 && ks > 0.0; }
  bool has_dashpots() const { return beta_n > 0.0 || beta_s > 0.0; }
};

// Throws std::invalid_argument naming the offending coefficient and its value.
void validate(const Material& m);

}  // namespace dem
