#include "dem/pipeline/formats/packing_csv.hpp"

#include <gtest/gtest.h>

#include <unistd.h>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <map>
#include <string>
#include <vector>

#include "dem/neighbor_search.hpp"

namespace {

namespace pl = dem::pipeline;

const std::string kBenchPacking = DEM_SHARED_DIR "/bench/packing_N4000.csv";

class PackingCsv : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = std::filesystem::temp_directory_path() /
           ("dem_packing_test_" + std::to_string(::getpid()) + "_" +
            ::testing::UnitTest::GetInstance()->current_test_info()->name());
    std::filesystem::create_directories(dir_);
  }
  void TearDown() override { std::filesystem::remove_all(dir_); }

  std::string write(const std::string& text) {
    const auto path = dir_ / ("packing" + std::to_string(files_++) + ".csv");
    std::ofstream(path, std::ios::binary) << text;
    return path.string();
  }
  // Reading text must fail with a message holding "<path>:<line>: " (line 0: no line) and
  // the fragment.
  void expect_error(const std::string& text, int line, const std::string& fragment) {
    const std::string path = write(text);
    const std::string where = line > 0 ? path + ":" + std::to_string(line) + ": " : path + ": ";
    try {
      pl::read_packing_csv(path, dem::Material{});
      ADD_FAILURE() << "accepted: " << text.substr(0, 200);
    } catch (const std::runtime_error& e) {
      const std::string message = e.what();
      EXPECT_EQ(message.rfind(where, 0), 0u) << message << "\nexpected to start with " << where;
      EXPECT_NE(message.find(fragment), std::string::npos) << message << "\nmissing " << fragment;
      EXPECT_EQ(message.find('\n'), std::string::npos) << message;
    }
  }

  std::filesystem::path dir_;
  int files_ = 0;
};

const std::string kUnitBox = "# Lx Ly Lz = 1 1 1\n";

TEST_F(PackingCsv, ReadsTheBenchPackingExactly) {
  const dem::Material material;
  const dem::System s = pl::read_packing_csv(kBenchPacking, material);
  ASSERT_EQ(s.particles.size(), 4000u);
  const double L = 0.0027717856363370401;
  EXPECT_EQ(s.cell.lengths, dem::Vec3(L, L, L));
  EXPECT_NEAR(L, 2.77178563633704e-3, 1e-17);
  EXPECT_TRUE(s.cell.periodic[0] && s.cell.periodic[1] && s.cell.periodic[2]);
  EXPECT_FALSE(s.cell.lees_edwards);
  EXPECT_FALSE(s.walls.present());

  // Row 0, bit for bit as printed with %.17g.
  EXPECT_EQ(s.particles.x[0],
            dem::Vec3(0.00097165466614927308, 0.0015166637377566627, 0.002416534519601791));
  std::map<double, int> per_radius;
  for (std::size_t i = 0; i < s.particles.size(); ++i) {
    EXPECT_EQ(s.particles.id[i], i);
    EXPECT_EQ(s.particles.kind[i], dem::Kind::grain);
    EXPECT_EQ(s.particles.mass[i], dem::sphere_mass(s.particles.radius[i], material.density));
    EXPECT_EQ(s.particles.v[i], dem::Vec3::Zero());
    EXPECT_EQ(s.particles.w[i], dem::Vec3::Zero());
    for (int a = 0; a < 3; ++a) {
      EXPECT_GE(s.particles.x[i][a], 0.0);
      EXPECT_LT(s.particles.x[i][a], L);
    }
    ++per_radius[s.particles.radius[i]];
  }
  const std::map<double, int> expected = {
      {7.4999999999999993e-05, 2478}, {0.0001, 1046}, {0.00012999999999999999, 476}};
  EXPECT_EQ(per_radius, expected);
  EXPECT_NEAR(s.particles.mass[0], 4.693539e-9, 1e-15);

  // Contacts in the file as written: pairs with r_ij < R_i + R_j (README table: 9380).
  std::vector<dem::PairCandidate> pairs;
  dem::find_pairs(s.particles.x, s.particles.radius, s.particles.kind, s.cell, 0.0, pairs);
  EXPECT_EQ(pairs.size(), 9380u);

  // The caller sets the numerics; the scene is then valid for the engine.
  dem::System ready = s;
  ready.numerics.dt = 7.5426379313334191e-08;
  ready.numerics.skin = 2e-5;
  EXPECT_NO_THROW(ready.initialize());
}

TEST_F(PackingCsv, ReadsVelocitiesAndSpinsFromTenColumns) {
  const std::string path = write(kUnitBox +
                                 "0.25,0.5,0.5,0.1,1,2,3,4,5,6\n"
                                 "0.75,0.5,0.5,0.1,-1,-2,-3,-4,-5,-6\n");
  const dem::System s = pl::read_packing_csv(path, dem::Material{});
  ASSERT_EQ(s.particles.size(), 2u);
  EXPECT_EQ(s.particles.v[0], dem::Vec3(1, 2, 3));
  EXPECT_EQ(s.particles.w[0], dem::Vec3(4, 5, 6));
  EXPECT_EQ(s.particles.v[1], dem::Vec3(-1, -2, -3));
  EXPECT_EQ(s.particles.w[1], dem::Vec3(-4, -5, -6));
  EXPECT_EQ(s.particles.id[1], 1u);
}

TEST_F(PackingCsv, WrapsCoordinatesWithinTheTolerance) {
  const std::string path = write(
      "# Lx Ly Lz = 1 2 4\n"
      "-1e-13,2,0.5,0.1\n"
      "0.5,-1e-30,4.000000000001,0.1\n");
  const dem::System s = pl::read_packing_csv(path, dem::Material{});
  EXPECT_EQ(s.cell.lengths, dem::Vec3(1, 2, 4));
  EXPECT_EQ(s.particles.x[0], dem::Vec3(1.0 - 1e-13, 0.0, 0.5));
  EXPECT_EQ(s.particles.x[1][1], 0.0) << "-1e-30 + L rounds to L, so it becomes 0";
  EXPECT_NEAR(s.particles.x[1][2], 1e-12, 1e-15);
  EXPECT_LT(s.particles.x[1][2], 4.0);
}

TEST_F(PackingCsv, ToleratesWindowsLineEnds) {
  const std::string path = write("# Lx Ly Lz = 1 1 1\r\n0.5,0.5,0.5,0.1\r\n");
  EXPECT_EQ(pl::read_packing_csv(path, dem::Material{}).particles.size(), 1u);
}

TEST_F(PackingCsv, MissingAndEmptyFiles) {
  expect_error("", 0, "empty file");
  expect_error(kUnitBox, 0, "no particles");
  const std::string missing = (dir_ / "nothere.csv").string();
  EXPECT_THROW(pl::read_packing_csv(missing, dem::Material{}), std::runtime_error);
  try {
    pl::read_packing_csv(missing, dem::Material{});
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find(missing + ": cannot open"), std::string::npos);
  }
}

TEST_F(PackingCsv, MalformedHeader) {
  expect_error("0.5,0.5,0.5,0.1\n", 1, "expected the header");
  expect_error("# Lx Ly = 1 1\n0.5,0.5,0.5,0.1\n", 1, "expected the header");
  expect_error("# Lx Ly Lz = 1 1\n0.5,0.5,0.5,0.1\n", 1, "three box lengths");
  expect_error("# Lx Ly Lz = 1 1 1 1\n0.5,0.5,0.5,0.1\n", 1, "three box lengths");
  expect_error("# Lx Ly Lz = 1 abc 1\n0.5,0.5,0.5,0.1\n", 1, "box length Ly 'abc' is not a number");
  expect_error("# Lx Ly Lz = 1,1,1\n0.5,0.5,0.5,0.1\n", 1, "three box lengths");
}

TEST_F(PackingCsv, NonPositiveOrNonFiniteBox) {
  expect_error("# Lx Ly Lz = 1 0 1\n0.5,0.5,0.5,0.1\n", 1, "box length Ly = 0 m must be > 0");
  expect_error("# Lx Ly Lz = -1 1 1\n0.5,0.5,0.5,0.1\n", 1, "box length Lx = -1 m must be > 0");
  expect_error("# Lx Ly Lz = 1 1 nan\n0.5,0.5,0.5,0.1\n", 1, "box length Lz 'nan' is not finite");
  expect_error("# Lx Ly Lz = inf 1 1\n0.5,0.5,0.5,0.1\n", 1, "box length Lx 'inf' is not finite");
}

TEST_F(PackingCsv, WrongColumnCount) {
  expect_error(kUnitBox + "0.5,0.5,0.5\n", 2, "expected 4 columns");
  expect_error(kUnitBox + "0.5,0.5,0.5,0.1,0\n", 2, "got 5");
  expect_error(kUnitBox + "0.25,0.5,0.5,0.1\n0.5 0.5 0.5 0.1\n", 3, "got 1");
}

TEST_F(PackingCsv, NotANumber) {
  expect_error(kUnitBox + "0.5,abc,0.5,0.1\n", 2, "y 'abc' is not a number");
  expect_error(kUnitBox + "0.5,0.5,,0.1\n", 2, "z '' is not a number");
  expect_error(kUnitBox + "0.5, 0.5,0.5,0.1\n", 2, "y ' 0.5' is not a number");
  expect_error(kUnitBox + "+0.5,0.5,0.5,0.1\n", 2, "x '+0.5' is not a number");
  expect_error(kUnitBox + "0.5,0.5,0.5,0.1x\n", 2, "radius '0.1x' is not a number");
  expect_error(kUnitBox + "0.5,0.5,0.5,0.1,0,0,0,0,0,\xff\n", 2, "wz '\\xff' is not a number");
}

TEST_F(PackingCsv, NaNAndInfinity) {
  expect_error(kUnitBox + "nan,0.5,0.5,0.1\n", 2, "x 'nan' is not finite");
  expect_error(kUnitBox + "0.5,0.5,0.5,inf\n", 2, "radius 'inf' is not finite");
  expect_error(kUnitBox + "0.5,0.5,0.5,0.1,0,-infinity,0,0,0,0\n", 2,
               "vy '-infinity' is not finite");
  expect_error(kUnitBox + "0.5,0.5,1e400,0.1\n", 2, "z '1e400' is out of the double range");
}

TEST_F(PackingCsv, NonPositiveRadius) {
  expect_error(kUnitBox + "0.5,0.5,0.5,0\n", 2, "radius = 0 m must be > 0");
  expect_error(kUnitBox + "0.25,0.5,0.5,0.1\n0.75,0.5,0.5,-0.1\n", 3,
               "radius = -0.1 m must be > 0");
}

TEST_F(PackingCsv, CoordinatesOutsideTheBox) {
  expect_error(kUnitBox + "1.5,0.5,0.5,0.1\n", 2, "x = 1.5 m is outside the box [0, 1)");
  expect_error(kUnitBox + "0.5,-0.001,0.5,0.1\n", 2, "y = -0.001 m is outside the box [0, 1)");
  expect_error(kUnitBox + "0.5,0.5,1.00001,0.1\n", 2, "z = 1.00001 m is outside the box");
}

TEST_F(PackingCsv, BlankLines) {
  expect_error(kUnitBox + "0.25,0.5,0.5,0.1\n\n0.75,0.5,0.5,0.1\n", 3, "blank line");
}

TEST_F(PackingCsv, OverlapsBeyondHalfTheSmallerRadius) {
  expect_error(kUnitBox + "0.5,0.5,0.5,0.1\n0.25,0.5,0.5,0.1\n0.5,0.5,0.5,0.05\n", 0,
               "the particles on lines 2 and 4 overlap by 0.15");
  // Across the periodic boundary: 0.02 apart through x = 0.
  expect_error(kUnitBox + "0.01,0.5,0.5,0.02\n0.99,0.5,0.5,0.02\n", 0, "lines 2 and 3 overlap");
  // 0.4 of the smaller radius is a deep but sane contact.
  const std::string path = write(kUnitBox + "0.5,0.5,0.5,0.1\n0.66,0.5,0.5,0.1\n");
  EXPECT_EQ(pl::read_packing_csv(path, dem::Material{}).particles.size(), 2u);
}

TEST_F(PackingCsv, BoxNarrowerThanAGrain) {
  expect_error("# Lx Ly Lz = 1 1 0.15\n0.5,0.5,0.05,0.1\n", 0, "narrower than the largest grain");
}

TEST_F(PackingCsv, MassFollowsTheMaterialDensity) {
  dem::Material heavy;
  heavy.density = 5000.0;
  const std::string path = write(kUnitBox + "0.5,0.5,0.5,0.1\n");
  const dem::System s = pl::read_packing_csv(path, heavy);
  EXPECT_EQ(s.particles.mass[0], dem::sphere_mass(0.1, 5000.0));
  EXPECT_EQ(s.material.density, 5000.0);
}

}  // namespace
