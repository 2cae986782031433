#include "dem/material.hpp"

#include <cmath>
#include <sstream>
#include <stdexcept>

namespace dem {

namespace {
void require(bool ok, const char* name, double value, const char* rule) {
  if (ok) return;
  std::ostringstream msg;
  msg << "material." << name << " = " << value << " is out of range (" << rule << ")";
  throw std::invalid_argument(msg.str());
}
}  // namespace

void validate(const Material& m) {
  require(std::isfinite(m.density) && m.density > 0, "density", m.density, "must be > 0 kg/m^3");
  require(std::isfinite(m.kn) && m.kn > 0, "kn", m.kn, "must be > 0 N/m");
  require(std::isfinite(m.ks) && m.ks >= 0, "ks", m.ks, "must be >= 0 N/m");
  require(std::isfinite(m.mu) && m.mu >= 0, "mu", m.mu, "must be >= 0");
  require(std::isfinite(m.mu_r) && m.mu_r >= 0, "mu_r", m.mu_r, "must be >= 0");
  require(std::isfinite(m.beta_n) && m.beta_n >= 0 && m.beta_n < 1, "beta_n", m.beta_n,
          "must be in [0, 1)");
  require(std::isfinite(m.beta_s) && m.beta_s >= 0 && m.beta_s < 1, "beta_s", m.beta_s,
          "must be in [0, 1)");
  const int mode = static_cast<int>(m.dashpot_mode);
  require(is_dashpot_mode(mode), "dashpot_mode", mode, "must be 0, 1, 2 or 3");
}

}  // namespace dem
