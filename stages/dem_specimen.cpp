// dem-specimen: a specimen of three grain sizes between rough pebble walls with periodic
// lateral boundaries (physics.md 3.3): random non-overlapping placement as a loose gas,
// homogeneous isotropic compression with the generation friction until e reaches the target
// (generation_target 'void_ratio') or the packing jams and carries generation_pressure
// ('pressure': e then follows from the generation friction, the paper's calibration knob).
// With specimen.friction_onset_void_ratio the gas is frictionless down to that void ratio and
// the generation friction acts from there on: the onset then sets the density at which the
// frictional network forms, the friction how many contacts it forms with.
// The void-ratio mode then relaxes at constant volume; the pressure mode ends in equilibrium.
// --from-csv imports a fully periodic packing instead.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <numbers>
#include <stdexcept>

#include "dem/pipeline/configuration/config.hpp"
#include "dem/pipeline/formats/packing_csv.hpp"
#include "dem/pipeline/runtime/loading_loop.hpp"
#include "dem/pipeline/runtime/stress_servo.hpp"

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

// The first p' >= p_cap of a compressed dissipative gas is often a cluster that buckles a
// moment later: hold p_cap with the consolidation servo (its gain, tolerance, equilibrium
// criterion and hold) until the packing carries it in equilibrium, then e is the
// generation's result. A packing that lets go of most of p_cap under the servo was not jammed:
// strong dashpots carried the stress at the compression's rate. Then it returns false, after
// the step's advance, and the compression goes on.
// A weakly damped packing can hold p_cap within the tolerance while the servo's corrections
// keep it vibrating: fuzz-scenes random 236 (beta_n 0.029, frictionless) held an unbalanced
// ratio of 3.2e-3 from 2e7 to 5e7 steps at gain 0.3 and settled within 5e5 steps at 0.05. So
// after every oscillating_patience steps of a held stress out of equilibrium the gain halves,
// down to min_gain_fraction of the configured one; a hold that settles sooner keeps its bits.
constexpr double unjammed_fraction = 0.25;          // of p_cap
constexpr uint64_t oscillating_patience = 1000000;  // steps
constexpr double min_gain_fraction = 1.0 / 16;
bool hold_generation_pressure(StageRun& run, LoadingLoop& loop, const ServoSettings& servo,
                              double p_cap, double max_rate) {
  System& s = run.system;
  double gain = servo.gain;
  uint64_t held_out_of_equilibrium = 0;  // steps since the last halving of the gain
  const double tolerance = servo.tolerance;
  const double unbalanced_limit = servo.unbalanced_ratio;
  const uint64_t hold_steps = servo.hold_steps;
  const uint64_t max_steps = servo.max_steps;
  const uint64_t control_interval = 10;
  const double control_time = control_interval * s.numerics.dt;
  const uint64_t first = loop.steps();
  uint64_t settled_since = 0;
  double unbalanced = -1.0;  // not measured yet: the stresses have not held within tolerance
  ServoReading last;
  bool unjammed = false;
  for (bool done = false; !done;) {
    loop.compute_forces();
    if (loop.steps() % control_interval == 0) {
      const ServoReading r = servo_control_step(s, loop, p_cap, gain, control_time, max_rate);
      last = r;
      if (r.stress.p < unjammed_fraction * p_cap) unjammed = done = true;
      settled_since = r.worst_error < tolerance ? settled_since + control_interval : 0;
      if (settled_since >= hold_steps) {
        unbalanced = measure(s).mean_unbalanced_ratio;
        if (unbalanced < unbalanced_limit) {
          loop.sample();
          set_rates(s, BoundaryRates{}, true);
          done = true;
        } else if ((held_out_of_equilibrium += control_interval) >= oscillating_patience &&
                   gain > servo.gain * min_gain_fraction) {
          gain *= 0.5;
          held_out_of_equilibrium = 0;
        }
      }
      if (loop.steps() % 1000 == 0) {
        char detail[160];
        std::snprintf(detail, sizeof detail,
                      "holding p'=%.3f kPa (target %.3f): e=%.4f  worst axis error %.2f%%",
                      r.stress.p / 1e3, p_cap / 1e3, s.volume() / s.grain_volume() - 1,
                      100 * r.worst_error);
        loop.progress().update(
            0.6 + 0.2 * std::min(1.0, double(settled_since) / std::max<uint64_t>(hold_steps, 1)),
            detail);
      }
    }
    loop.advance();
    if (!done && loop.steps() - first >= max_steps) {
      // Which criterion failed: the stresses' tolerance over the hold, or the equilibrium.
      char why[320];
      if (unbalanced < 0)
        std::snprintf(why, sizeof why,
                      "the stresses never held within consolidation.tolerance = %g for "
                      "consolidation.hold_steps = %llu steps; last worst axis error %.3g%% on %s",
                      tolerance, static_cast<unsigned long long>(hold_steps),
                      100 * last.worst_error, servo_axis_name(last.worst_axis));
      else
        std::snprintf(why, sizeof why,
                      "last unbalanced ratio %.3g vs consolidation.unbalanced_ratio = %g, at "
                      "%g of consolidation.gain",
                      unbalanced, unbalanced_limit, gain / servo.gain);
      throw std::runtime_error(
          "the generation servo did not reach equilibrium at specimen.generation_pressure = " +
          std::to_string(p_cap) + " Pa within consolidation.max_steps = " +
          std::to_string(max_steps) + " steps (" + why + ")");
    }
  }
  return !unjammed;
}

// A void-ratio compression whose mean stress passes jam_factor x the generation pressure has
// jammed, unless that stress goes when the cell stops: then the compression goes on at half the
// rate, down to min_rate_scale of it.
constexpr double jam_factor = 20.0;
constexpr double min_rate_scale = 1.0 / 64;
// Steps with the cell held before the stress is read again: the contacts last 7-18 steps at
// the default step (dem-restitution), so the relative velocities that carry the dashpots'
// stress are damped within a few hundred at any beta that gives such a stress.
constexpr uint64_t jam_test_steps = 1000;

// Stops the cell and steps on for jam_test_steps; the mean stress then (Pa). Called with this
// step's forces computed and returns in the same phase.
double pressure_when_held(LoadingLoop& loop) {
  System& s = loop.system();
  set_rates(s, BoundaryRates{}, true);
  for (uint64_t k = 0; k < jam_test_steps; ++k) {
    loop.advance();
    loop.compute_forces();
  }
  return stress_state(s).p;
}

void generate(StageRun& run) {
  const nlohmann::json& c = run.config;
  const SpecimenSettings spec = specimen_settings(c);
  const StageNumerics numerics_section = numerics_settings(c);
  const size_t n = spec.n_grains;
  const std::vector<double>& d = spec.diameters_m;
  const std::vector<double>& f = spec.mass_fractions;
  const double e_target = spec.void_ratio;
  const double aspect = spec.aspect;
  const bool walls = spec.walls;
  const double pebble_d = spec.wall_pebble_diameter_m;
  const double p_cap = spec.generation_pressure_pa;
  const bool to_pressure = spec.to_pressure;
  const double e_friction_onset = spec.friction_onset_void_ratio;
  const double frictionless_rate_factor = spec.frictionless_rate_factor;
  const uint64_t relax_steps = spec.relax_steps;
  // The generation's pressure hold uses the consolidation's servo.
  const ServoSettings hold = servo_settings(c, "consolidation");
  if (to_pressure) require_reachable_equilibrium(c, "consolidation", "specimen.generation_mu");
  const LoopSettings numerics = loop_settings(c);
  SplitMix64 rng{numerics_section.seed};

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
  s.material.mu = spec.generation_mu;
  s.material.mu_r = spec.generation_mu_r;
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
  set_new_state_numerics(s, numerics_section);
  // A compression frictionless for part of the way, or nearly so, collapses with the normal
  // dashpot as its main damping: at a weak one its energy closure asks for a smaller step.
  const double generation_friction = e_friction_onset > 0.0 ? 0.0 : spec.generation_mu;
  const double dt_factor_used =
      accurate_dt_factor(numerics_section.dt_factor, generation_friction, s.material.beta_n);
  s.numerics.dt *= dt_factor_used / numerics_section.dt_factor;
  s.initialize();
  // The time step above is the frictional network's; a frictionless gas is stable at it too.
  const Material generation_material = s.material;
  bool frictionless = e_friction_onset > 0.0;
  if (frictionless) s.material.mu = s.material.mu_r = 0.0;

  LoadingLoop loop(run, numerics, "specimen", 0.0);
  // Compress homogeneously at the quasi-static rate for the generation pressure.
  const double rate = loop.quasi_static_rate(p_cap);
  const double grain_volume = s.grain_volume();
  const double frictionless_rate = rate * frictionless_rate_factor;
  // Halved each time the compression's stress turns out to be its dashpots' (below, and the
  // pressure hold's unjamming).
  double rate_scale = 1.0;
  auto compress = [&] {
    set_rates(
        s,
        BoundaryRates{Vec3::Constant(-rate_scale * (frictionless ? frictionless_rate : rate)), 0.0},
        true);
  };
  compress();
  const double e_start = s.volume() / grain_volume - 1;
  // Denser than any random packing of spheres: a compression that gets here never jammed.
  const double e_never_jammed = 0.35;
  for (bool generated = false; !generated;) {
    bool compressing = true;
    while (compressing) {
      const double e = s.volume() / grain_volume - 1;
      if (frictionless && e <= e_friction_onset) {
        s.material = generation_material;
        frictionless = false;
        if (frictionless_rate != rate) compress();
      }
      loop.compute_forces();
      // In the pressure mode the stress is read often: the first p' >= p_cap hands over to the
      // servo before the compression overshoots.
      const bool read_stress = loop.steps() % (to_pressure ? 20 : 200) == 0;
      const double p = read_stress ? stress_state(s).p : 0.0;
      // A frictionless gas's collisions may carry many times p_cap when it is compressed fast;
      // only one compressed past its jamming point carries a thousand times.
      if (frictionless && p > 1000 * p_cap)
        throw std::runtime_error(
            "the frictionless gas jammed at e = " + std::to_string(e) +
            ", above specimen.friction_onset_void_ratio = " + std::to_string(e_friction_onset) +
            " (p' = " + std::to_string(p) +
            " Pa > 1000 x specimen.generation_pressure): raise the onset void ratio");
      if (to_pressure ? read_stress && !frictionless && p >= p_cap : e <= e_target) {
        if (!to_pressure) loop.sample();
        set_rates(s, BoundaryRates{}, true);
        compressing = false;
      } else if (loop.steps() % 200 == 0) {
        // In the void-ratio mode the gas's collisional pressure stays far below p_cap at this
        // rate; a mean stress far above it means a frictional skeleton has jammed.
        // Strong dashpots carry a stress of their own that grows with the rate (2 beta I
        // sqrt(kappa) of p' in the affine estimate, several times p_cap for beta ~ 0.9): so
        // before calling it a jam, the cell stops; a skeleton keeps its stress, the dashpots'
        // part goes with the relative velocities, and the compression goes on at half the rate.
        if (!to_pressure && p > jam_factor * p_cap) {
          const double p_held = pressure_when_held(loop);
          if (p_held > jam_factor * p_cap || rate_scale <= min_rate_scale)
            throw std::runtime_error(
                "the packing jammed at e = " + std::to_string(e) + " above the target " +
                std::to_string(e_target) +
                " (p' = " + std::to_string(p_held > jam_factor * p_cap ? p_held : p) + " Pa > " +
                std::to_string(static_cast<int>(jam_factor)) + " x specimen.generation_pressure" +
                (p_held > jam_factor * p_cap
                     ? std::string(" with the cell held")
                     : " at 1/" + std::to_string(static_cast<int>(1 / min_rate_scale)) +
                           " of the quasi-static rate") +
                "): lower specimen.generation_mu or material.beta_n/beta_s, or set "
                "specimen.generation_target to 'pressure'");
          rate_scale *= 0.5;
          compress();
        }
        if (to_pressure && e < e_never_jammed)
          throw std::runtime_error("the packing reached e = " + std::to_string(e) +
                                   " without jamming at specimen.generation_pressure = " +
                                   std::to_string(p_cap) + " Pa");
        // To a pressure, the void ratio the gas jams at is the result, so none is shown as the
        // goal (specimen.void_ratio only scales the progress bar).
        char detail[128];
        if (to_pressure)
          std::snprintf(detail, sizeof detail, "compressing to p'=%.2f kPa: e=%.4f  p'=%.2f kPa",
                        p_cap / 1e3, e, p / 1e3);
        else
          std::snprintf(detail, sizeof detail, "compressing: e=%.4f (target %.4f)  p'=%.2f kPa", e,
                        e_target, p / 1e3);
        loop.progress().update(
            (to_pressure ? 0.6 : 0.8) * std::clamp((e_start - e) / (e_start - e_target), 0.0, 1.0),
            detail);
      }
      loop.advance();
    }
    generated = !to_pressure || hold_generation_pressure(run, loop, hold, p_cap, rate);
    if (!generated) {
      if (rate_scale <= min_rate_scale)
        throw std::runtime_error(
            "the packing let go of specimen.generation_pressure = " + std::to_string(p_cap) +
            " Pa under the servo at 1/" + std::to_string(static_cast<int>(1 / min_rate_scale)) +
            " of the quasi-static rate: the dashpots, not a skeleton, carried it; lower "
            "material.beta_n/beta_s");
      rate_scale *= 0.5;
      compress();
    }
  }
  // Relax at constant volume so that the collisions of the compression die out (the servo of
  // the pressure mode already ended in equilibrium).
  const uint64_t relax = to_pressure ? 0 : relax_steps;
  for (uint64_t k = 0; k < relax; ++k) {
    loop.compute_forces();
    if (k + 1 == relax) loop.sample();
    if (k % 1000 == 0) loop.progress().update(0.8 + 0.2 * k / relax, "relaxing at constant volume");
    loop.advance();
  }
  loop.finish();
  const Measurements& m = loop.last();
  run.output_kind = "specimen";
  run.carried.strain_reference_m = shear_displacement(s);
  run.summary = {{"grains", n},
                 {"class_counts", counts},
                 {"generation_target", to_pressure ? "pressure" : "void_ratio"},
                 {"void_ratio_target", e_target},
                 {"friction_onset_void_ratio", e_friction_onset},
                 {"width_m", s.cell.lengths.x()},
                 {"height_m", walls ? s.walls.gap() : s.cell.lengths.z()},
                 {"void_ratio", m.void_ratio},
                 {"p", m.p},
                 {"coordination", m.coordination},
                 {"pebbles_per_wall", walls ? s.walls.bottom().pebbles.size() : 0},
                 {"dt_factor", dt_factor_used},
                 {"compression_rate_scale", rate_scale}};
}

void import_csv(StageRun& run) {
  const std::string path = run.arguments["from_csv"];
  run.system = read_packing_csv(path, material_from(run.config));
  System& s = run.system;
  set_new_state_numerics(s, numerics_settings(run.config));
  s.initialize();
  LoadingLoop loop(run, loop_settings(run.config), "import", 0.0);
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
  run.carried.strain_reference_m = 0.0;
  run.summary = {{"grains", run.system.particles.size()},
                 {"void_ratio", loop.last().void_ratio},
                 {"p", loop.last().p},
                 {"source", path}};
}

}  // namespace

int main(int argc, char** argv) {
  StageSpec spec;
  spec.executable = "dem-specimen";
  spec.protocol = [](StageRun& run) {
    if (run.arguments.contains("from_csv"))
      import_csv(run);
    else
      generate(run);
  };
  return stage_main(argc, argv, spec);
}
