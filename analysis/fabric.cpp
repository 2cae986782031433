#include "fabric.hpp"

#include <algorithm>
#include <cmath>
#include <numbers>
#include <stdexcept>

#include <Eigen/Eigenvalues>

namespace dem::analysis {

namespace {

constexpr double degrees_per_radian = 180.0 / std::numbers::pi;
// Below this in-plane length a normal has no meaningful in-plane angle (atan2(0, 0) would put
// it at 0 degrees and bias that bin).
constexpr double min_in_plane_length = 1e-12;

const char axis_letters[] = "xyz";

void check_weights(const std::vector<Vector3>& normals, const std::vector<double>& weights) {
  if (!weights.empty() && weights.size() != normals.size())
    throw std::invalid_argument("fabric: " + std::to_string(weights.size()) + " weights for " +
                                std::to_string(normals.size()) + " normals");
  for (double w : weights)
    if (!(w >= 0.0) || !std::isfinite(w))
      throw std::invalid_argument("fabric: weights must be finite and non-negative");
}

double weight_of(const std::vector<double>& weights, size_t i) {
  return weights.empty() ? 1.0 : weights[i];
}

}  // namespace

std::string Plane::name() const {
  return {axis_letters[u], axis_letters[v]};
}

std::optional<Plane> parse_plane(const std::string& name) {
  if (name.size() != 2) return std::nullopt;
  const auto axis = [](char c) -> int {
    switch (c) {
      case 'x':
        return 0;
      case 'y':
        return 1;
      case 'z':
        return 2;
      default:
        return -1;
    }
  };
  const int u = axis(name[0]), v = axis(name[1]);
  if (u < 0 || v < 0 || u == v) return std::nullopt;
  return Plane{u, v};
}

double wrap_deg(double angle_deg, double period) {
  double wrapped = std::fmod(angle_deg, period);
  if (wrapped < 0.0) wrapped += period;
  // fmod of a tiny negative number plus the period can round up to the period itself.
  if (wrapped >= period) wrapped = 0.0;
  return wrapped;
}

double paper_angle_deg(double theta_deg) {
  return wrap_deg(180.0 - theta_deg);
}

CircularHistogram circular_histogram(const std::vector<Vector3>& normals,
                                     const std::vector<double>& weights, const Plane& plane,
                                     int bins, bool paper_angles) {
  if (bins < 1) throw std::invalid_argument("fabric: the number of bins must be at least 1");
  check_weights(normals, weights);
  CircularHistogram h;
  h.bin_width_deg = 360.0 / bins;
  h.count.assign(bins, 0.0);
  h.weight.assign(bins, 0.0);
  h.fraction.assign(bins, 0.0);
  const auto bin_of = [&](double angle_deg) {
    const size_t bin = static_cast<size_t>(wrap_deg(angle_deg) / h.bin_width_deg);
    return std::min(bin, static_cast<size_t>(bins - 1));
  };
  double total = 0.0;
  for (size_t i = 0; i < normals.size(); ++i) {
    const double nu = normals[i][plane.u], nv = normals[i][plane.v];
    if (std::hypot(nu, nv) < min_in_plane_length) {
      ++h.undefined;
      continue;
    }
    double theta = wrap_deg(std::atan2(nv, nu) * degrees_per_radian);
    if (paper_angles) theta = paper_angle_deg(theta);
    const double w = weight_of(weights, i);
    for (double angle : {theta, theta + 180.0}) {
      const size_t bin = bin_of(angle);
      h.count[bin] += 1.0;
      h.weight[bin] += w;
    }
    total += 2.0 * w;
    ++h.contacts;
  }
  if (total > 0.0)
    for (int b = 0; b < bins; ++b) h.fraction[b] = h.weight[b] / total;
  return h;
}

FabricTensor fabric_tensor(const std::vector<Vector3>& normals, const std::vector<double>& weights,
                           const Plane& plane) {
  check_weights(normals, weights);
  if (normals.empty()) throw std::invalid_argument("fabric: no contacts");
  FabricTensor f;
  double total = 0.0;
  for (size_t i = 0; i < normals.size(); ++i) {
    // Normalised again so that a normal stored in single-precision-like rounding cannot
    // pull the trace away from 1.
    const Vector3 n = normals[i].normalized();
    const double w = weight_of(weights, i);
    f.F += w * n * n.transpose();
    total += w;
  }
  if (!(total > 0.0)) throw std::invalid_argument("fabric: the weights sum to zero");
  f.F /= total;
  f.contacts = normals.size();
  f.deviator = f.F - Matrix3::Identity() / 3.0;
  f.anisotropy = 7.5 * f.deviator;
  f.scalar_anisotropy = std::sqrt(1.5 * f.anisotropy.cwiseProduct(f.anisotropy).sum());

  const Eigen::SelfAdjointEigenSolver<Matrix3> solver(f.F);
  for (int k = 0; k < 3; ++k) {
    const int column = 2 - k;  // the solver sorts ascending; we list the major value first
    PrincipalDirection& p = f.principal[k];
    p.value = solver.eigenvalues()[column];
    p.direction = solver.eigenvectors().col(column);
    int largest = 0;
    p.direction.cwiseAbs().maxCoeff(&largest);
    if (p.direction[largest] < 0.0) p.direction = -p.direction;
    p.in_plane_deg = wrap_deg(
        std::atan2(p.direction[plane.v], p.direction[plane.u]) * degrees_per_radian, 180.0);
  }
  return f;
}

PlaneFourierFit plane_fourier_fit(const std::vector<Vector3>& normals,
                                  const std::vector<double>& weights, const Plane& plane) {
  check_weights(normals, weights);
  PlaneFourierFit fit;
  double total = 0.0;
  for (size_t i = 0; i < normals.size(); ++i) {
    const Eigen::Vector2d m(normals[i][plane.u], normals[i][plane.v]);
    const double length = m.norm();
    if (length < min_in_plane_length) continue;
    const Eigen::Vector2d unit = m / length;
    const double w = weight_of(weights, i);
    fit.phi += w * unit * unit.transpose();
    total += w;
    ++fit.contacts;
  }
  if (!(total > 0.0)) return fit;
  fit.phi /= total;
  const double c = fit.phi(0, 0) - 0.5, s = fit.phi(0, 1);
  fit.a2 = 4.0 * std::hypot(c, s);
  fit.theta_a_deg = wrap_deg(0.5 * std::atan2(s, c) * degrees_per_radian, 180.0);
  return fit;
}

}  // namespace dem::analysis
