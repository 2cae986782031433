// dem-specimen: a specimen of three grain sizes between rough pebble walls with periodic
// lateral boundaries, generated at the target void ratio (physics.md 3.3): random
// non-overlapping placement as a loose gas, homogeneous isotropic compression with the
// generation friction until e reaches the target, then relaxation at constant volume.
// --from-csv imports a fully periodic packing instead.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <numbers>
#include <stdexcept>

#include "dem/pipeline/config.hpp"
#include "dem/pipeline/loading_loop.hpp"
#include "dem/pipeline/packing_csv.hpp"

using namespace dem;
using namespace dem::pipeline;

namespace {

// splitmix64: a tiny generator whose output is fixed by its definition, so a seed gives the
// same specimen with any compiler and standard library.
struct SplitMix64 {
  uint64_t state;
  uint64_t next() {
    uint64_t z = (state += 0x9E3779B97F4A7C15ull);
    z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
    z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
    return z ^ (z >> 31);
  }
  double uniform() { return static_cast<double>(next() >> 11) * 0x1.0p-53; }
};

// Grain counts per size class from mass fractions, by largest remainder (deterministic).
std::vector<size_t> class_counts(size_t n, const std::vector<double>& d,
                                 const std::vector<double>& f) {
  std::vector<double> weight(d.size());
  double total = 0;
  for (size_t k = 0; k < d.size(); ++k) total += weight[k] = f[k] / (d[k] * d[k] * d[k]);
  std::vector<size_t> count(d.size());
  std::vector<std::pair<double, size_t>> remainder;
  size_t assigned = 0;
  for (size_t k = 0; k < d.size(); ++k) {
    const double exact = n * weight[k] / total;
    count[k] = static_cast<size_t>(std::floor(exact));
    assigned += count[k];
    remainder.push_back({-(exact - count[k]), k});
  }
  std::sort(remainder.begin(), remainder.end());
  for (size_t r = 0; assigned < n; ++r, ++assigned) ++count[remainder[r % d.size()].second];
  return count;
}

// Uniform grid of occupied positions for the non-overlap test during placement.
class PlacementGrid {
 public:
  PlacementGrid(Vec3 lo, Vec3 hi, double cell, std::array<bool, 3> periodic)
      : lo_(lo), size_(hi - lo), periodic_(periodic) {
    for (int a = 0; a < 3; ++a) n_[a] = std::max(1, static_cast<int>(size_[a] / cell));
    bins_.resize(static_cast<size_t>(n_[0]) * n_[1] * n_[2]);
  }
  bool free(const Vec3& x, double r, const std::vector<Vec3>& pos,
            const std::vector<double>& rad) const {
    int b[3];
    for (int a = 0; a < 3; ++a) b[a] = bin(x[a], a);
    for (int dz = -2; dz <= 2; ++dz)
      for (int dy = -2; dy <= 2; ++dy)
        for (int dx = -2; dx <= 2; ++dx) {
          int c[3] = {b[0] + dx, b[1] + dy, b[2] + dz};
          bool skip = false;
          for (int a = 0; a < 3; ++a) {
            if (periodic_[a])
              c[a] = ((c[a] % n_[a]) + n_[a]) % n_[a];
            else if (c[a] < 0 || c[a] >= n_[a])
              skip = true;
          }
          if (skip) continue;
          for (uint32_t j : bins_[flat(c)]) {
            Vec3 d = pos[j] - x;
            for (int a = 0; a < 3; ++a)
              if (periodic_[a]) d[a] -= size_[a] * std::round(d[a] / size_[a]);
            if (d.norm() < r + rad[j]) return false;
          }
        }
    return true;
  }
  void insert(const Vec3& x, uint32_t index) {
    int b[3];
    for (int a = 0; a < 3; ++a) b[a] = bin(x[a], a);
    bins_[flat(b)].push_back(index);
  }

 private:
  int bin(double v, int a) const {
    return std::clamp(static_cast<int>((v - lo_[a]) / size_[a] * n_[a]), 0, n_[a] - 1);
  }
  size_t flat(const int* c) const {
    return (static_cast<size_t>(c[2]) * n_[1] + c[1]) * n_[0] + c[0];
  }
  Vec3 lo_, size_;
  std::array<bool, 3> periodic_;
  int n_[3];
  std::vector<std::vector<uint32_t>> bins_;
};

void add_wall(System& s, uint64_t& next_id, double width, double z, double radius, int per_side) {
  Wall w;
  w.z = z;
  w.pebble_radius = radius;
  const double a = width / per_side;
  for (int j = 0; j < per_side; ++j)
    for (int i = 0; i < per_side; ++i)
      w.pebbles.push_back(
          static_cast<uint32_t>(s.particles.add(next_id++, Kind::wall, radius, s.material.density,
                                                Vec3((i + 0.5) * a, (j + 0.5) * a, z))));
  s.walls.list.push_back(std::move(w));
}

void generate(StageRun& run) {
  const nlohmann::json& c = run.config;
  const size_t n = static_cast<size_t>(integer_at(c, "specimen.n_grains"));
  const std::vector<double> d = numbers_at(c, "specimen.diameters");
  const std::vector<double> f = numbers_at(c, "specimen.mass_fractions");
  const double e_target = number_at(c, "specimen.void_ratio");
  const double aspect = number_at(c, "specimen.aspect");
  const bool walls = flag_at(c, "specimen.walls");
  const double pebble_d = number_at(c, "specimen.wall_pebble_diameter");
  const double p_cap = number_at(c, "specimen.generation_pressure");
  SplitMix64 rng{static_cast<uint64_t>(integer_at(c, "numerics.seed"))};

  const std::vector<size_t> counts = class_counts(n, d, f);
  double solid = 0;
  for (size_t k = 0; k < d.size(); ++k)
    solid += counts[k] * std::numbers::pi * std::pow(d[k], 3) / 6;
  // A gas at solid fraction 0.3: random sequential placement still succeeds quickly.
  const double gas_fraction = 0.3;
  const double width = std::cbrt(solid / gas_fraction / aspect);
  const double height = aspect * width;  // between the walls' contact planes

  System& s = run.system;
  s.material = material_from(c);
  s.material.mu = number_at(c, "specimen.generation_mu");
  s.material.mu_r = number_at(c, "specimen.generation_mu_r");
  s.cell.periodic = {true, true, !walls};
  const double rp = 0.5 * pebble_d;
  s.cell.lengths = Vec3(width, width, walls ? height + 2 * rp : height);
  const double z_lo = walls ? rp : 0.0, z_hi = walls ? rp + height : height;

  // Largest grains first: they are the hardest to place.
  std::vector<double> radii;
  for (size_t k = d.size(); k-- > 0;)
    for (size_t i = 0; i < counts[k]; ++i) radii.push_back(0.5 * d[k]);
  const double r_max = radii.front();
  PlacementGrid grid(Vec3(0, 0, z_lo), Vec3(width, width, z_hi), 2 * r_max, {true, true, !walls});
  std::vector<Vec3> placed;
  std::vector<double> placed_r;
  for (size_t g = 0; g < radii.size(); ++g) {
    const double r = radii[g];
    bool ok = false;
    for (int attempt = 0; attempt < 100000 && !ok; ++attempt) {
      const double zr = walls ? r : 0.0;
      const Vec3 x(rng.uniform() * width, rng.uniform() * width,
                   z_lo + zr + rng.uniform() * (z_hi - z_lo - 2 * zr));
      if (!grid.free(x, r, placed, placed_r)) continue;
      grid.insert(x, static_cast<uint32_t>(placed.size()));
      placed.push_back(x);
      placed_r.push_back(r);
      ok = true;
    }
    if (!ok)
      throw std::runtime_error("could not place grain " + std::to_string(g) + " without overlap");
  }
  uint64_t next_id = 0;
  for (size_t g = 0; g < placed.size(); ++g)
    s.particles.add(next_id++, Kind::grain, placed_r[g], s.material.density, placed[g]);
  if (walls) {
    const int per_side = std::max(1, static_cast<int>(std::lround(width / pebble_d)));
    add_wall(s, next_id, width, 0.0, rp, per_side);
    add_wall(s, next_id, width, height + 2 * rp, rp, per_side);
  }
  // Time step and skin from the configuration, with the generation friction.
  s.numerics.mass_scale = number_at(c, "numerics.density_scaling");
  s.numerics.skin = number_at(c, "numerics.skin_fraction") * mean_grain_diameter(s.particles);
  s.numerics.dt = number_at(c, "numerics.dt_factor") * critical_time_step(s);
  s.initialize();

  LoadingLoop loop(run, "specimen", 0.0);
  // Compress homogeneously at the quasi-static rate for the generation pressure.
  const double rate = loop.quasi_static_rate(p_cap);
  const double grain_volume = s.grain_volume();
  set_rates(s, BoundaryRates{Vec3::Constant(-rate), 0.0}, true);
  const double e_start = s.volume() / grain_volume - 1;
  bool compressing = true;
  while (compressing) {
    loop.compute_forces();
    const double e = s.volume() / grain_volume - 1;
    if (e <= e_target) {
      loop.sample();
      set_rates(s, BoundaryRates{}, true);
      compressing = false;
    } else if (loop.steps() % 200 == 0) {
      const StressState st = stress_state(s);
      // The gas's collisional pressure is of order p_cap at this rate by construction; a mean
      // stress far above it means a frictional skeleton has jammed.
      if (st.p > 20 * p_cap)
        throw std::runtime_error(
            "the packing jammed at e = " + std::to_string(e) + " above the target " +
            std::to_string(e_target) + " (p' = " + std::to_string(st.p) +
            " Pa > 20 x specimen.generation_pressure): lower specimen.generation_mu");
      char detail[128];
      std::snprintf(detail, sizeof detail, "compressing: e=%.4f (target %.4f)  p'=%.2f kPa", e,
                    e_target, st.p / 1e3);
      loop.progress().update(0.8 * (e_start - e) / (e_start - e_target), detail);
    }
    loop.advance();
  }
  // Relax at constant volume so that the collisions of the compression die out.
  const uint64_t relax = static_cast<uint64_t>(integer_at(c, "specimen.relax_steps"));
  for (uint64_t k = 0; k < relax; ++k) {
    loop.compute_forces();
    if (k + 1 == relax) loop.sample();
    if (k % 1000 == 0) loop.progress().update(0.8 + 0.2 * k / relax, "relaxing at constant volume");
    loop.advance();
  }
  loop.finish();
  const Measurements& m = loop.last();
  run.output_kind = "specimen";
  run.extras.controller["strain_reference_m"] = shear_displacement(s);
  run.summary = {{"grains", n},
                 {"class_counts", counts},
                 {"width_m", s.cell.lengths.x()},
                 {"height_m", walls ? s.walls.gap() : s.cell.lengths.z()},
                 {"void_ratio", m.void_ratio},
                 {"p", m.p},
                 {"coordination", m.coordination},
                 {"pebbles_per_wall", walls ? s.walls.bottom().pebbles.size() : 0}};
}

void import_csv(StageRun& run) {
  const std::string path = run.arguments["from_csv"];
  run.system = read_packing_csv(path, material_from(run.config));
  System& s = run.system;
  s.numerics.mass_scale = number_at(run.config, "numerics.density_scaling");
  s.numerics.skin =
      number_at(run.config, "numerics.skin_fraction") * mean_grain_diameter(s.particles);
  s.numerics.dt = number_at(run.config, "numerics.dt_factor") * critical_time_step(s);
  s.initialize();
  LoadingLoop loop(run, "import", 0.0);
  loop.compute_forces();
  loop.sample();
  loop.finish();
  // The forces just computed advanced the contact springs: start the state afresh from the
  // file, keeping the numerics (the reference `s` is run.system itself).
  const NumericsSettings numerics = s.numerics;
  run.system = read_packing_csv(path, material_from(run.config));
  run.system.numerics = numerics;
  run.system.initialize();
  run.output_kind = "specimen";
  run.extras.controller["strain_reference_m"] = 0.0;
  run.summary = {{"grains", run.system.particles.size()},
                 {"void_ratio", loop.last().void_ratio},
                 {"p", loop.last().p},
                 {"source", path}};
}

}  // namespace

int main(int argc, char** argv) {
  StageSpec spec;
  spec.executable = "dem-specimen";
  spec.stage = "specimen";
  spec.description = "generate a specimen at the target void ratio, or import a packing";
  spec.needs_input = false;
  spec.add_options = [](CLI::App& app) {
    auto csv = std::make_shared<std::string>();
    app.add_option("--from-csv", *csv, "import a packing (shared/bench format), fully periodic");
    return std::function<nlohmann::json()>([csv] {
      return csv->empty() ? nlohmann::json::object() : nlohmann::json{{"from_csv", *csv}};
    });
  };
  spec.protocol = [](StageRun& run) {
    if (run.arguments.contains("from_csv"))
      import_csv(run);
    else
      generate(run);
  };
  return stage_main(argc, argv, spec);
}
