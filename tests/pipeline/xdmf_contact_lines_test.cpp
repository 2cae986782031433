// The contact network the XDMF sidecar draws: which contacts become lines, where their ends lie
// across periodic and Lees-Edwards boundaries, and how the sidecar prints them.
#include <gtest/gtest.h>

#include <cmath>
#include <string>
#include <vector>

#include "dem/measure.hpp"
#include "dem/pipeline/formats/contact_lines.hpp"
#include "dem/pipeline/formats/state_hash.hpp"
#include "dem/pipeline/formats/xdmf.hpp"
#include "scenes.hpp"

namespace dem::pipeline {
namespace {

using test::count_of;

Measurements measured_after_forces(const System& state) {
  System copy = state;
  copy.compute_forces();
  return measure(copy);
}

// The image k with to = x2 + H k, or a failure where `to` is no image of particle 2.
Image image_of(const System& s, const ContactLine& line, const Vec3& x2) {
  const Vec3 d = line.to - x2;
  const double kz = std::round(d.z() / s.cell.lengths.z());
  const double sheared = s.cell.lees_edwards ? kz * s.cell.shear_offset : 0.0;
  const Image k(static_cast<int32_t>(std::round((d.x() - sheared) / s.cell.lengths.x())),
                static_cast<int32_t>(std::round(d.y() / s.cell.lengths.y())),
                static_cast<int32_t>(kz));
  EXPECT_LT((x2 + s.cell.image_shift(k) - line.to).norm(), 1e-12)
      << "contact " << line.id1 << "-" << line.id2;
  return k;
}

void expect_lines_join_touching_images(const System& s) {
  const std::string hash_before = state_hash(s);
  const std::vector<ContactLine> lines = grain_contact_lines(s);
  EXPECT_EQ(state_hash(s), hash_before) << "building the lines changed the state";

  const Measurements m = measured_after_forces(s);
  ASSERT_GT(m.grain_contacts, 0u);
  EXPECT_EQ(lines.size(), m.grain_contacts);

  size_t across_boundary = 0, sliding = 0;
  for (size_t k = 0; k < lines.size(); ++k) {
    const ContactLine& line = lines[k];
    const size_t i = s.particles.index_of(line.id1), j = s.particles.index_of(line.id2);
    EXPECT_LE(line.id1, line.id2);
    if (k > 0) {
      const ContactLine& previous = lines[k - 1];
      EXPECT_TRUE(previous.id1 < line.id1 ||
                  (previous.id1 == line.id1 && previous.id2 <= line.id2));
    }
    EXPECT_EQ(line.from, s.particles.x[i]);
    const double reach = s.particles.radius[i] + s.particles.radius[j];
    const double length = (line.to - line.from).norm();
    EXPECT_LT(length, reach);
    EXPECT_GT(length, 0.99 * reach);
    across_boundary += image_of(s, line, s.particles.x[j]) != Image::Zero();
    EXPECT_TRUE(std::isfinite(line.normal_force) && line.normal_force > 0.0);
    EXPECT_TRUE(std::isfinite(line.shear_force) && line.shear_force >= 0.0);
    EXPECT_LE(line.shear_force, s.material.mu * line.normal_force * (1 + 1e-9));
    sliding += line.sliding;
  }
  EXPECT_GT(across_boundary, 0u) << "no contact crossed the cell boundary: nothing was checked";
  EXPECT_DOUBLE_EQ(static_cast<double>(sliding) / lines.size(), m.sliding_fraction);
}

TEST(XdmfContactLines, PeriodicContactsJoinTheTouchingImage) {
  System s = test::make_scene(test::Boundary::periodic);
  s.run(50);
  expect_lines_join_touching_images(s);
}

TEST(XdmfContactLines, LeesEdwardsContactsJoinTheShiftedImage) {
  System s = test::make_scene(test::Boundary::lees_edwards);
  s.run(300);
  ASSERT_GT(std::abs(s.cell.shear_offset), 1e-6) << "the cell has not sheared";
  expect_lines_join_touching_images(s);
}

TEST(XdmfContactLines, WallPebbleContactsAreLeftOut) {
  System s = test::make_scene(test::Boundary::walls);
  s.run(50);
  const Measurements m = measured_after_forces(s);
  ASSERT_GT(m.wall_contacts, 0u);
  const std::vector<ContactLine> lines = grain_contact_lines(s);
  EXPECT_EQ(lines.size(), m.grain_contacts);
  for (const ContactLine& line : lines) {
    EXPECT_TRUE(s.particles.is_grain(s.particles.index_of(line.id1)));
    EXPECT_TRUE(s.particles.is_grain(s.particles.index_of(line.id2)));
  }
}

TEST(XdmfContactLines, SidecarPrintsOnePolylinePerContactWithItsCellData) {
  ContactLine a;
  a.from = Vec3(0.001, 0.002, 0.003);
  a.to = Vec3(-0.000125, 0.0025, 0.0035);
  a.normal_force = 0.123456789012;
  a.shear_force = 0.01;
  a.sliding = true;
  a.id1 = 3;
  a.id2 = 17;
  ContactLine b = a;
  b.normal_force = 2.5;
  b.sliding = false;
  b.rolling_slip = true;
  b.id2 = 40;
  const std::string xml = xdmf_sidecar_text("state.h5", 5, {a, b});

  EXPECT_NE(xml.find("TopologyType=\"Polyline\" NumberOfElements=\"2\" NodesPerElement=\"2\""),
            std::string::npos)
      << xml;
  EXPECT_NE(xml.find("Dimensions=\"2 2\" NumberType=\"Int\" Precision=\"4\">\n0 1\n2 3\n"),
            std::string::npos);
  EXPECT_NE(xml.find("Dimensions=\"4 3\" NumberType=\"Float\" Precision=\"8\">\n"
                     "0.001 0.002 0.003\n-0.000125 0.0025 0.0035\n"
                     "0.001 0.002 0.003\n-0.000125 0.0025 0.0035\n"),
            std::string::npos);
  for (const auto& [name, values] :
       std::vector<std::pair<std::string, std::string>>{{"normal_force", "0.123456789\n2.5\n"},
                                                        {"shear_force", "0.01\n0.01\n"},
                                                        {"sliding", "1\n0\n"},
                                                        {"rolling_slip", "0\n1\n"},
                                                        {"id1", "3\n3\n"},
                                                        {"id2", "17\n40\n"}}) {
    const size_t at = xml.find("<Attribute Name=\"" + name +
                               "\" AttributeType=\"Scalar\" "
                               "Center=\"Cell\">");
    ASSERT_NE(at, std::string::npos) << name;
    const size_t values_at = xml.find("\">\n", xml.find("<DataItem", at)) + 3;
    EXPECT_EQ(xml.substr(values_at, values.size()), values) << name;
  }
  // The particles stay references into the checkpoint, with their own connectivity.
  EXPECT_NE(xml.find("Dimensions=\"5 1\" NumberType=\"Int\" Precision=\"4\">\n0\n1\n2\n3\n4\n"),
            std::string::npos);
  EXPECT_EQ(count_of(xml, "<Grid Name="), 3u);
}

TEST(XdmfContactLines, SidecarOfAStateWithoutContactsHasAnEmptyContactGrid) {
  const std::string xml = xdmf_sidecar_text("state.h5", 3, {});
  EXPECT_NE(xml.find("TopologyType=\"Polyline\" NumberOfElements=\"0\" NodesPerElement=\"2\""),
            std::string::npos)
      << xml;
  EXPECT_NE(xml.find("Dimensions=\"0 3\""), std::string::npos);
  EXPECT_EQ(count_of(xml, "Center=\"Cell\""), 6u);
}

}  // namespace
}  // namespace dem::pipeline
