#pragma once
// Small scenes shared by the engine tests.
#include <cmath>
#include <fstream>
#include <numbers>
#include <random>
#include <sstream>
#include <stdexcept>
#include <string>

#include "dem/impact.hpp"
#include "dem/system.hpp"

namespace dem::test {

// Coefficient of normal restitution of the linear spring-dashpot with damping ratio beta.
inline double theory_restitution(double beta) {
  return dem::theory_restitution(beta);
}

// An open (non-periodic) box big enough that its volume does not matter.
inline System open_scene(const Material& m) {
  System s;
  s.material = m;
  s.cell.periodic = {false, false, false};
  s.cell.lengths = Vec3(1e-2, 1e-2, 1e-2);
  return s;
}

inline Material undamped(Material m = {}) {
  m.beta_n = 0.0;
  m.beta_s = 0.0;
  return m;
}

// Random grains in a periodic box without overlaps (rejection sampling), radii drawn from the
// three given values, random velocities of magnitude up to vmax.
inline System random_periodic_gas(size_t n, double box, uint64_t seed, double vmax,
                                  const Material& m,
                                  std::array<double, 3> radii = {7e-5, 9e-5, 1.15e-4}) {
  System s;
  s.material = m;
  s.cell.lengths = Vec3::Constant(box);
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  for (size_t tries = 0; s.particles.size() < n; ++tries) {
    if (tries > 200000) throw std::runtime_error("random_periodic_gas: box too small");
    const double r = radii[std::min<size_t>(2, static_cast<size_t>(u(rng) * 3))];
    const Vec3 x(u(rng) * box, u(rng) * box, u(rng) * box);
    bool ok = true;
    for (size_t j = 0; j < s.particles.size() && ok; ++j) {
      Vec3 d = s.particles.x[j] - x;
      for (int a = 0; a < 3; ++a) d[a] -= box * std::round(d[a] / box);
      ok = d.norm() > r + s.particles.radius[j];
    }
    if (!ok) continue;
    const Vec3 v = vmax * Vec3(u(rng) - 0.5, u(rng) - 0.5, u(rng) - 0.5);
    s.particles.add(s.particles.size(), Kind::grain, r, m.density, x, v);
  }
  return s;
}

// Minimal reader of the shared bench packings (format in shared/bench/README.md); the
// validated reader lives in the pipeline.
inline System load_bench_packing(const std::string& path, const Material& m) {
  std::ifstream in(path);
  if (!in) throw std::runtime_error("cannot open " + path);
  std::string line;
  std::getline(in, line);
  const auto eq = line.find('=');
  std::istringstream head(line.substr(eq + 1));
  System s;
  s.material = m;
  head >> s.cell.lengths.x() >> s.cell.lengths.y() >> s.cell.lengths.z();
  while (std::getline(in, line)) {
    for (char& c : line)
      if (c == ',') c = ' ';
    std::istringstream row(line);
    double x, y, z, r;
    row >> x >> y >> z >> r;
    s.particles.add(s.particles.size(), Kind::grain, r, m.density, Vec3(x, y, z));
  }
  return s;
}

// A grain (id 2, radius 0.1 mm) between one pebble of the bottom wall (id 0) and one of the top
// wall (id 1), both 0.09 mm, each overlapping the grain by `overlap` (m), in a periodic x-y cell
// with z bounded by the walls. Numerics are left to the caller, then initialize().
inline System grain_between_pebbles(const Material& m, double overlap) {
  System s;
  s.material = m;
  s.cell.periodic = {true, true, false};
  s.cell.lengths = Vec3(6e-4, 6e-4, 1e-3);
  const double rp = 9e-5, rg = 1e-4;
  const Vec3 centre(3e-4, 3e-4, 5e-4);
  const Vec3 reach(0, 0, rp + rg - overlap);
  const size_t bottom = s.particles.add(0, Kind::wall, rp, m.density, centre - reach);
  const size_t top = s.particles.add(1, Kind::wall, rp, m.density, centre + reach);
  s.particles.add(2, Kind::grain, rg, m.density, centre);
  Wall wb, wt;
  wb.pebbles = {static_cast<uint32_t>(bottom)};
  wt.pebbles = {static_cast<uint32_t>(top)};
  wb.z = s.particles.x[bottom].z();
  wt.z = s.particles.x[top].z();
  wb.pebble_radius = wt.pebble_radius = rp;
  s.walls.list = {wb, wt};
  return s;
}

inline std::string bench_path(const std::string& name) {
  return std::string(DEM_SHARED_DIR) + "/bench/" + name;
}

// The shared 4,000-grain packing under Lees-Edwards simple shear at `shear_rate` (1/s),
// started as the affine velocity field.
inline System sheared_bench_packing(double shear_rate, double dt = 7.5426379313334191e-08,
                                    double skin = 1e-5) {
  Material m;
  System s = load_bench_packing(bench_path("packing_N4000.csv"), m);
  s.cell.lees_edwards = true;
  s.cell.shear_rate = shear_rate;
  s.numerics.skin = skin;
  s.numerics.dt = dt;
  s.initialize();
  s.add_affine_velocity(Vec3::Zero(), shear_rate);
  return s;
}

}  // namespace dem::test
