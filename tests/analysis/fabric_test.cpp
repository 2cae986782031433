#include "fabric.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <numbers>
#include <random>
#include <stdexcept>

namespace dem::analysis {
namespace {

constexpr double pi = std::numbers::pi;
const Plane xz{0, 2};

Vector3 in_xz(double theta_deg) {
  const double t = theta_deg * pi / 180.0;
  return {std::cos(t), 0.0, std::sin(t)};
}

// Points on the unit sphere spread as evenly as a spiral lattice allows: a contact set whose
// fabric is isotropic to O(1/N).
std::vector<Vector3> fibonacci_sphere(int n) {
  std::vector<Vector3> points;
  const double golden_angle = pi * (3.0 - std::sqrt(5.0));
  for (int i = 0; i < n; ++i) {
    const double y = 1.0 - 2.0 * (i + 0.5) / n;
    const double r = std::sqrt(1.0 - y * y);
    const double phi = golden_angle * i;
    points.emplace_back(r * std::cos(phi), y, r * std::sin(phi));
  }
  return points;
}

TEST(FabricAngles, PaperAngleMirrorsAboutTheVerticalAxis) {
  EXPECT_DOUBLE_EQ(paper_angle_deg(135.0), 45.0);  // sigma_1 of positive shear, both conventions
  EXPECT_DOUBLE_EQ(paper_angle_deg(315.0), 225.0);
  EXPECT_DOUBLE_EQ(paper_angle_deg(0.0), 180.0);
  EXPECT_DOUBLE_EQ(paper_angle_deg(180.0), 0.0);
  EXPECT_DOUBLE_EQ(paper_angle_deg(200.0), 340.0);
  EXPECT_DOUBLE_EQ(wrap_deg(-1e-18), 0.0);  // must not round up to 360
  EXPECT_DOUBLE_EQ(wrap_deg(370.0), 10.0);
  EXPECT_DOUBLE_EQ(wrap_deg(190.0, 180.0), 10.0);
}

TEST(FabricAngles, PlanesParse) {
  ASSERT_TRUE(parse_plane("xz"));
  EXPECT_EQ(parse_plane("xz")->u, 0);
  EXPECT_EQ(parse_plane("xz")->v, 2);
  EXPECT_EQ(parse_plane("zy")->name(), "zy");
  EXPECT_FALSE(parse_plane("xx"));
  EXPECT_FALSE(parse_plane("xw"));
  EXPECT_FALSE(parse_plane("xyz"));
  EXPECT_FALSE(parse_plane(""));
}

TEST(FabricHistogram, KnownAnglesLandInTheirBinsAndOpposite) {
  // 5 deg -> bins 0 and 18; 95 deg -> bins 9 and 27; 185 deg is the same contact line as 5.
  const std::vector<Vector3> normals = {in_xz(5.0), in_xz(95.0), in_xz(185.0)};
  const CircularHistogram h = circular_histogram(normals, {}, xz, 36);
  ASSERT_EQ(h.count.size(), 36u);
  EXPECT_DOUBLE_EQ(h.bin_width_deg, 10.0);
  EXPECT_DOUBLE_EQ(h.bin_lo_deg(9), 90.0);
  EXPECT_DOUBLE_EQ(h.bin_hi_deg(9), 100.0);
  EXPECT_EQ(h.contacts, 3u);
  EXPECT_EQ(h.count[0], 2.0);
  EXPECT_EQ(h.count[18], 2.0);
  EXPECT_EQ(h.count[9], 1.0);
  EXPECT_EQ(h.count[27], 1.0);
  double total = 0.0;
  for (double c : h.count) total += c;
  EXPECT_EQ(total, 6.0);
  EXPECT_DOUBLE_EQ(h.fraction[0], 2.0 / 6.0);
  EXPECT_DOUBLE_EQ(h.fraction[27], 1.0 / 6.0);
}

TEST(FabricHistogram, PaperAnglesBinTheMirroredAngle) {
  // theta = 135 deg (our sigma_1 direction of positive shear) is 45 deg in the paper's angles.
  const CircularHistogram h = circular_histogram({in_xz(135.0)}, {}, xz, 36, true);
  EXPECT_DOUBLE_EQ(h.fraction[4], 0.5);   // [40, 50)
  EXPECT_DOUBLE_EQ(h.fraction[22], 0.5);  // [220, 230)
  const CircularHistogram ours = circular_histogram({in_xz(135.0)}, {}, xz, 36);
  EXPECT_DOUBLE_EQ(ours.fraction[13], 0.5);  // [130, 140)
  EXPECT_DOUBLE_EQ(ours.fraction[31], 0.5);  // [310, 320)
}

TEST(FabricHistogram, CentrallySymmetricAndNormalisedForAnySet) {
  std::mt19937_64 generator(7);
  std::normal_distribution<double> gauss;
  std::vector<Vector3> normals;
  std::vector<double> forces;
  for (int i = 0; i < 5000; ++i) {
    // Biased towards +x+z so that the histogram is far from uniform.
    normals.push_back(
        Vector3(gauss(generator) + 1.0, gauss(generator), gauss(generator) + 0.5).normalized());
    forces.push_back(std::abs(gauss(generator)) * 1e-3);
  }
  for (int bins : {36, 24, 72}) {
    for (bool paper : {false, true}) {
      for (const std::vector<double>* weights :
           {&forces, static_cast<std::vector<double>*>(nullptr)}) {
        const CircularHistogram h = circular_histogram(
            normals, weights ? *weights : std::vector<double>{}, xz, bins, paper);
        double sum = 0.0;
        for (int b = 0; b < bins; ++b) {
          sum += h.fraction[b];
          EXPECT_EQ(h.count[b], h.count[(b + bins / 2) % bins]) << "bin " << b;
          EXPECT_NEAR(h.fraction[b], h.fraction[(b + bins / 2) % bins], 1e-15) << "bin " << b;
        }
        EXPECT_NEAR(sum, 1.0, 1e-12);
        EXPECT_EQ(h.contacts, normals.size());
      }
    }
  }
}

TEST(FabricHistogram, ForceWeightsShareOutTheFraction) {
  const CircularHistogram h = circular_histogram({in_xz(0.0), in_xz(90.0)}, {3.0, 1.0}, xz, 4);
  // Bins of 90 deg: 0 -> bins 0 and 2, 90 -> bins 1 and 3.
  EXPECT_DOUBLE_EQ(h.fraction[0], 3.0 / 8.0);
  EXPECT_DOUBLE_EQ(h.fraction[2], 3.0 / 8.0);
  EXPECT_DOUBLE_EQ(h.fraction[1], 1.0 / 8.0);
  EXPECT_DOUBLE_EQ(h.weight[0], 3.0);
  EXPECT_DOUBLE_EQ(h.count[0], 1.0);
}

TEST(FabricHistogram, NormalsPerpendicularToThePlaneAreLeftOut) {
  const CircularHistogram h = circular_histogram({Vector3(0, 1, 0), in_xz(35.0)}, {}, xz, 36);
  EXPECT_EQ(h.undefined, 1u);
  EXPECT_EQ(h.contacts, 1u);
  EXPECT_DOUBLE_EQ(h.fraction[3], 0.5);
}

TEST(FabricHistogram, IsotropicSetProjectsUniformly) {
  // Rotational symmetry about y makes the xz-angle of an isotropic set uniform.
  const CircularHistogram h = circular_histogram(fibonacci_sphere(36000), {}, xz, 36);
  for (double f : h.fraction) EXPECT_NEAR(f, 1.0 / 36.0, 0.03 / 36.0);
}

TEST(FabricHistogram, RejectsBadInput) {
  EXPECT_THROW(circular_histogram({in_xz(0)}, {}, xz, 0), std::invalid_argument);
  EXPECT_THROW(circular_histogram({in_xz(0)}, {1.0, 2.0}, xz, 36), std::invalid_argument);
  EXPECT_THROW(circular_histogram({in_xz(0)}, {-1.0}, xz, 36), std::invalid_argument);
  EXPECT_THROW(fabric_tensor({}, {}, xz), std::invalid_argument);
  EXPECT_THROW(fabric_tensor({in_xz(0)}, {0.0}, xz), std::invalid_argument);
}

TEST(FabricTensor, IsotropicSetGivesAThirdOfTheIdentity) {
  const FabricTensor f = fabric_tensor(fibonacci_sphere(20000), {}, xz);
  EXPECT_EQ(f.contacts, 20000u);
  EXPECT_NEAR(f.F.trace(), 1.0, 1e-12);
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j) EXPECT_NEAR(f.F(i, j), i == j ? 1.0 / 3.0 : 0.0, 1e-3);
  EXPECT_LT(f.scalar_anisotropy, 5e-3);
  const PlaneFourierFit fit = plane_fourier_fit(fibonacci_sphere(20000), {}, xz);
  EXPECT_LT(fit.a2, 5e-3);
}

TEST(FabricTensor, SingleDirectionIsItsOwnDyad) {
  const Vector3 n = in_xz(30.0);
  const FabricTensor f = fabric_tensor(std::vector<Vector3>(10, n), {}, xz);
  const Matrix3 dyad = n * n.transpose();
  EXPECT_TRUE(f.F.isApprox(dyad, 1e-14)) << f.F;
  EXPECT_TRUE(f.deviator.isApprox(dyad - Matrix3::Identity() / 3.0, 1e-14));
  // a_ij = 15/2 (n n - I/3): eigenvalues 5, -5/2, -5/2, so a = sqrt(3/2 (25 + 2 * 25/4)) = 7.5.
  EXPECT_NEAR(f.scalar_anisotropy, 7.5, 1e-12);
  EXPECT_NEAR(f.principal[0].value, 1.0, 1e-12);
  EXPECT_NEAR(f.principal[1].value, 0.0, 1e-12);
  EXPECT_NEAR(std::abs(f.principal[0].direction.dot(n)), 1.0, 1e-12);
  EXPECT_NEAR(f.principal[0].in_plane_deg, 30.0, 1e-9);

  const PlaneFourierFit fit = plane_fourier_fit(std::vector<Vector3>(10, n), {}, xz);
  EXPECT_NEAR(fit.a2, 2.0, 1e-12);
  EXPECT_NEAR(fit.theta_a_deg, 30.0, 1e-9);
}

TEST(FabricTensor, TiltSignFollowsTheConvention) {
  // physics.md 4.4: a_xz < 0 when normals gather near 135/315 deg (sigma_1 of positive shear).
  const FabricTensor positive = fabric_tensor({in_xz(135.0), in_xz(130.0), in_xz(140.0)}, {}, xz);
  EXPECT_LT(positive.anisotropy(0, 2), 0.0);
  EXPECT_NEAR(positive.principal[0].in_plane_deg, 135.0, 1e-9);
  const FabricTensor negative = fabric_tensor({in_xz(45.0), in_xz(225.0)}, {}, xz);
  EXPECT_NEAR(negative.anisotropy(0, 2), 7.5 * 0.5, 1e-12);
  EXPECT_NEAR(negative.principal[0].in_plane_deg, 45.0, 1e-9);
  EXPECT_NEAR(plane_fourier_fit({in_xz(135.0)}, {}, xz).theta_a_deg, 135.0, 1e-9);
}

TEST(FabricTensor, WeightsCountAsMultiplicity) {
  const std::vector<Vector3> normals = {in_xz(0.0), in_xz(90.0), Vector3(0, 1, 0)};
  const FabricTensor weighted = fabric_tensor(normals, {2.0, 1.0, 1.0}, xz);
  const FabricTensor repeated =
      fabric_tensor({in_xz(0.0), in_xz(0.0), in_xz(90.0), Vector3(0, 1, 0)}, {}, xz);
  EXPECT_TRUE(weighted.F.isApprox(repeated.F, 1e-14));
  EXPECT_NEAR(weighted.F(0, 0), 0.5, 1e-14);
}

// A uniaxial density E(n) ~ 1 + a_ij n_i n_j: the fabric tensor's a_ij recovers the input
// coefficients (the 15/2 is what makes this so), to sampling accuracy.
TEST(FabricTensor, RecoversTheCoefficientsOfASecondOrderDensity) {
  Matrix3 a_true = Matrix3::Zero();
  a_true(0, 2) = a_true(2, 0) = 0.3;
  a_true(0, 0) = 0.1;
  a_true(2, 2) = -0.1;
  std::vector<Vector3> normals;
  std::vector<double> weights;
  for (const Vector3& n : fibonacci_sphere(40000)) {
    normals.push_back(n);
    weights.push_back(1.0 + n.dot(a_true * n));
  }
  const FabricTensor f = fabric_tensor(normals, weights, xz);
  EXPECT_TRUE(f.anisotropy.isApprox(a_true, 1e-2)) << f.anisotropy;
}

}  // namespace
}  // namespace dem::analysis
