#pragma once
// Fabric of a contact network from its unit contact normals (physics.md 4.4): the circular
// histogram of orientations in a coordinate plane, the second-order fabric tensor and the 2D
// Fourier fit. Pure functions on a list of normals and weights, so that they can be checked on
// hand-built contact sets without a simulation.
//
// Angle convention: in the plane (u, v) (xz: u = x, v = z) theta = atan2(n_v, n_u) in degrees,
// in [0, 360), counter-clockwise from +u towards +v. The paper's angle for the xz-plane is
// theta_paper = 180 - theta (mod 360), see paper_angle_deg().
#include <array>
#include <optional>
#include <string>
#include <vector>

#include <Eigen/Core>

namespace dem::analysis {

using Vector3 = Eigen::Vector3d;
using Matrix3 = Eigen::Matrix3d;
using Matrix2 = Eigen::Matrix2d;

// A coordinate plane, named by its two in-plane axes (first axis = angle 0).
struct Plane {
  int u = 0;  // axis index of angle 0
  int v = 2;  // axis index of angle 90 degrees
  std::string name() const;
};
// "xz", "xy", "yz" (and their reverses "zx", "yx", "zy", which swap the angle's axes); nullopt
// for anything else.
std::optional<Plane> parse_plane(const std::string& name);

inline constexpr char theta_convention[] =
    "theta = atan2(n_v, n_u) in degrees in [0, 360), counter-clockwise from +u towards +v "
    "(xz-plane: u = x, v = z); every contact is counted at theta and theta + 180";
inline constexpr char paper_convention[] = "theta_paper = 180 - theta (mod 360)";

// Maps an angle of our convention (degrees) to the paper's (degrees, in [0, 360)).
double paper_angle_deg(double theta_deg);
// Wraps any angle (degrees) into [0, period).
double wrap_deg(double angle_deg, double period = 360.0);

struct CircularHistogram {
  double bin_width_deg = 0.0;
  std::vector<double> count;     // entries per bin: every contact adds 2 (at theta, theta+180)
  std::vector<double> weight;    // summed weights per bin (equals count for unit weights)
  std::vector<double> fraction;  // weight / total weight; sums to 1 when anything was binned
  size_t contacts = 0;           // contacts binned
  size_t undefined = 0;          // contacts normal to the plane (no in-plane direction): not binned
  double bin_lo_deg(size_t i) const { return bin_width_deg * static_cast<double>(i); }
  double bin_hi_deg(size_t i) const { return bin_width_deg * static_cast<double>(i + 1); }
};

// Histogram of the in-plane orientation of `normals` over `bins` equal bins [lo, hi) starting at
// 0 degrees. Each contact is counted once at theta and once at theta + 180 (n and -n describe
// the same contact), with its weight, so the histogram is centrally symmetric whenever `bins`
// is even. `weights` empty means unit weights; otherwise one non-negative weight per normal.
// Projection is unweighted by the out-of-plane component: every contact counts whatever n_y.
// With `paper_angles`, contacts are binned by paper_angle_deg(theta) instead of theta.
// Throws std::invalid_argument for bins < 1, mismatched or negative weights.
CircularHistogram circular_histogram(const std::vector<Vector3>& normals,
                                     const std::vector<double>& weights, const Plane& plane,
                                     int bins, bool paper_angles = false);

struct PrincipalDirection {
  double value = 0.0;       // eigenvalue of F
  Vector3 direction;        // unit eigenvector (sign chosen so that its largest component > 0)
  double in_plane_deg = 0;  // orientation of its projection on the plane, in [0, 180)
};

struct FabricTensor {
  size_t contacts = 0;
  Matrix3 F = Matrix3::Zero();           // (1/W) sum w n n^T, trace 1
  Matrix3 deviator = Matrix3::Zero();    // F - I/3
  Matrix3 anisotropy = Matrix3::Zero();  // a_ij = 15/2 F'_ij: E(n) ~ (1 + a_ij n_i n_j)/(4 pi)
  double scalar_anisotropy = 0.0;        // a = sqrt(3/2 a_ij a_ij)
  std::array<PrincipalDirection, 3> principal;  // major first
};

// Second-order fabric tensor of `normals` (weighted like circular_histogram). The principal
// directions' in-plane angles use `plane`. Throws std::invalid_argument for an empty set or a
// zero total weight.
FabricTensor fabric_tensor(const std::vector<Vector3>& normals, const std::vector<double>& weights,
                           const Plane& plane);

struct PlaneFourierFit {
  size_t contacts = 0;
  Matrix2 phi = Matrix2::Zero();  // (1/W) sum w m m^T over unit projections m = (n_u, n_v)/|.|
  double a2 = 0.0;                // E(theta) = (1 + a2 cos 2(theta - theta_a)) / (2 pi)
  double theta_a_deg = 0.0;       // in [0, 180)
};

// The 2D Fourier fit of the in-plane orientations: a2 = 4 sqrt((phi_uu - 1/2)^2 + phi_uv^2),
// theta_a = 1/2 atan2(phi_uv, phi_uu - 1/2). Contacts normal to the plane are left out.
PlaneFourierFit plane_fourier_fit(const std::vector<Vector3>& normals,
                                  const std::vector<double>& weights, const Plane& plane);

}  // namespace dem::analysis
