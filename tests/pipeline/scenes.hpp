#pragma once
// Small scenes and scratch folders shared by the pipeline tests.
#include <unistd.h>

#include <cstdint>
#include <filesystem>
#include <fstream>
#include <random>
#include <sstream>
#include <string>

#include <gtest/gtest.h>

#include "dem/system.hpp"

namespace dem::pipeline::test {

// Occurrences of `piece` in `text`, overlapping ones included.
inline size_t count_of(const std::string& text, const std::string& piece) {
  size_t count = 0;
  for (size_t at = text.find(piece); at != std::string::npos; at = text.find(piece, at + 1))
    ++count;
  return count;
}

// A folder of its own per test (and per process, as ctest may run tests side by side), removed
// when the test ends.
class ScratchDir {
 public:
  ScratchDir() {
    const ::testing::TestInfo* info = ::testing::UnitTest::GetInstance()->current_test_info();
    path_ = std::filesystem::temp_directory_path() /
            ("dem_pipeline_" + std::string(info->test_suite_name()) + "_" + info->name() + "_" +
             std::to_string(::getpid()));
    std::filesystem::remove_all(path_);
    std::filesystem::create_directories(path_);
  }
  ~ScratchDir() {
    std::error_code ignored;
    std::filesystem::remove_all(path_, ignored);
  }
  std::string file(const std::string& name) const { return (path_ / name).string(); }
  const std::filesystem::path& path() const { return path_; }

 private:
  std::filesystem::path path_;
};

// A program this project builds, by name.
inline std::string bin(const std::string& name) {
  return std::string(DEM_BIN_DIR) + "/" + name;
}

// One of n choices, uniformly (the fuzz tests' dice).
inline size_t pick(std::mt19937_64& rng, size_t n) {
  return std::uniform_int_distribution<size_t>(0, n - 1)(rng);
}

inline std::string read_whole_file(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  std::ostringstream bytes;
  bytes << in.rdbuf();
  return bytes.str();
}

enum class Boundary { periodic, lees_edwards, walls };

// Uniform in [0, 1) from the raw 64-bit stream, whose values the standard fixes (unlike those
// of std::uniform_real_distribution), so scenes are the same with every standard library.
inline double unit_random(std::mt19937_64& generator) {
  return static_cast<double>(generator() >> 11) * 0x1.0p-53;
}

// 4 x 4 x 3 grains of radius about 1 mm on a slightly jittered 2 mm lattice, so that every grain
// touches its lattice neighbours with overlaps of a few micrometres. All grains drift with
// 0.05 m/s along x on top of random velocities of a few cm/s, so that the Verlet skin
// (5 % of a diameter) runs out every few hundred steps. Material: dem::Material defaults.
// - periodic: fully periodic cell.
// - lees_edwards: the same, sheared at 10 1/s (cell rate and affine grain velocities).
// - walls: z bounded by a bottom and a top wall of 4 x 4 pebbles each, moving at -0.01 and
//   +0.01 m/s along x; x and y periodic.
inline System make_scene(Boundary boundary, uint64_t seed = 20240601) {
  constexpr double spacing = 2.0e-3;  // m
  constexpr double radius = 1.0e-3;   // m
  constexpr int nx = 4, ny = 4, nz = 3;
  std::mt19937_64 generator(seed);
  const auto centred = [&generator]() { return 2.0 * unit_random(generator) - 1.0; };

  System s;
  const bool walls = boundary == Boundary::walls;
  // With walls the grain layers sit between pebble layers at z = 0 and z = (nz + 1) spacing.
  const double z_first = walls ? spacing : 0.5 * spacing;
  const double height = walls ? (nz + 1) * spacing : nz * spacing;
  s.cell.lengths = Vec3(nx * spacing, ny * spacing, height);
  s.cell.periodic = {true, true, !walls};

  uint64_t next_id = 0;
  for (int k = 0; k < nz; ++k)
    for (int j = 0; j < ny; ++j)
      for (int i = 0; i < nx; ++i) {
        const Vec3 jitter = 0.5e-6 * Vec3(centred(), centred(), centred());
        const Vec3 position =
            Vec3((i + 0.5) * spacing, (j + 0.5) * spacing, z_first + k * spacing) + jitter;
        const Vec3 velocity = Vec3(0.05, 0.0, 0.0) + 0.02 * Vec3(centred(), centred(), centred());
        const Vec3 spin = 20.0 * Vec3(centred(), centred(), centred());
        const double r = radius * (1.0 + 0.002 * unit_random(generator));
        s.particles.add(next_id++, Kind::grain, r, s.material.density, position, velocity, spin);
      }

  if (walls) {
    Wall bottom, top;
    for (Wall* wall : {&bottom, &top}) {
      const bool is_top = wall == &top;
      wall->z = is_top ? height : 0.0;
      wall->pebble_radius = radius;
      wall->velocity = Vec3(is_top ? 0.01 : -0.01, 0.0, 0.0);
      // Ids far from the grains' (and not in index order), as a real specimen's might be.
      uint64_t pebble_id = is_top ? 2000 : 1000;
      for (int j = 0; j < ny; ++j)
        for (int i = 0; i < nx; ++i) {
          const Vec3 position((i + 0.5) * spacing, (j + 0.5) * spacing, wall->z);
          wall->pebbles.push_back(static_cast<uint32_t>(
              s.particles.add(pebble_id++, Kind::wall, radius, s.material.density, position)));
        }
    }
    s.walls.list = {bottom, top};
  }

  if (boundary == Boundary::lees_edwards) {
    s.cell.lees_edwards = true;
    s.cell.shear_rate = 10.0;  // 1/s
    s.add_affine_velocity(Vec3::Zero(), 10.0);
  }

  s.numerics.skin = 0.05 * 2.0 * radius;
  s.numerics.dt = 1.0;  // placeholder: initialize() wants a positive step; set below
  s.initialize();
  s.numerics.dt = 0.5 * critical_time_step(s);
  return s;
}

}  // namespace dem::pipeline::test
