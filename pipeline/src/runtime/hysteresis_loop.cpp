#include "dem/pipeline/runtime/hysteresis_loop.hpp"

#include <algorithm>
#include <numbers>

namespace dem::pipeline {

void HysteresisLoop::add(double time_s, double strain, double tau_pa) {
  time_.push_back(time_s);
  strain_.push_back(strain);
  tau_.push_back(tau_pa);
}

LoopMeasures HysteresisLoop::close() {
  LoopMeasures m;
  const size_t n = time_.size();
  m.points = n;
  if (n == 0) return m;
  const double duration = time_.back() - time_.front();
  m.tau_drift_pa = tau_.back() - tau_.front();
  const double drift_rate = duration > 0 ? m.tau_drift_pa / duration : 0.0;
  auto detrended = [&](size_t k) { return tau_[k] - drift_rate * (time_[k] - time_.front()); };
  m.strain_min = m.strain_max = strain_[0];
  m.tau_min = m.tau_max = detrended(0);
  for (size_t k = 1; k < n; ++k) {
    const double tau = detrended(k);
    m.dissipated_work_j_per_m3 += 0.5 * (tau + detrended(k - 1)) * (strain_[k] - strain_[k - 1]);
    m.strain_min = std::min(m.strain_min, strain_[k]);
    m.strain_max = std::max(m.strain_max, strain_[k]);
    m.tau_min = std::min(m.tau_min, tau);
    m.tau_max = std::max(m.tau_max, tau);
  }
  const double strain_range = m.strain_max - m.strain_min;
  const double tau_range = m.tau_max - m.tau_min;
  if (strain_range > 0) m.secant_modulus_pa = tau_range / strain_range;
  // W = (tau_range / 2) (strain_range / 2) / 2
  const double elastic_work = tau_range * strain_range / 8;
  if (elastic_work > 0)
    m.damping_ratio = m.dissipated_work_j_per_m3 / (4 * std::numbers::pi * elastic_work);
  const double t = time_.back(), gamma = strain_.back(), tau = tau_.back();
  time_.assign(1, t);
  strain_.assign(1, gamma);
  tau_.assign(1, tau);
  return m;
}

}  // namespace dem::pipeline
