// dem-bench: throughput of the engine on the shared benchmark packings under the shared
// protocol (shared/bench/README.md): constant-volume Lees-Edwards simple shear at 10 1/s,
// Table 1 material, dt = 0.2 sqrt(m_min/k_n). Or, with --checkpoint, a stage's own scene (its
// walls, material, time step and skin) in a state a stage wrote, such as a liquefied one,
// sheared at constant volume at --rate. Neighbour rebuilds and integration are timed;
// loading the input, counting contacts and a warm-up are not. The warm-up runs up to and
// including the first neighbour rebuild: that rebuild is the first to write the engine's
// scratch memory, and on this VM the page faults of those fresh megabytes cost as much as
// the rebuild itself, a one-off that the stages' 10^5-step runs never notice.
#include <CLI/CLI.hpp>
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <iostream>
#include <nlohmann/json.hpp>
#include <stdexcept>
#include <string>
#include <vector>

#include "dem/boundary_control.hpp"
#include "dem/measure.hpp"
#include "dem/pipeline/formats/checkpoint.hpp"
#include "dem/pipeline/formats/packing_csv.hpp"
#include "dem/pipeline/formats/state_hash.hpp"

#ifdef _OPENMP
#include <omp.h>
#endif

namespace {

struct Run {
  double wall_s;
  double mean_contacts;
  double mean_pairs;  // in the neighbour list, touching or not
  uint64_t rebuilds;
  uint64_t warm_up_steps;
  std::string state_hash;  // of the state after the run
};

double median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  const size_t n = v.size();
  return n % 2 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
}

size_t active_contacts(const dem::System& s) {
  size_t n = 0;
  for (size_t c = 0; c < s.pairs.size(); ++c) n += s.pairs.active(c);
  return n;
}

// A shared packing starts the Lees-Edwards shear from rest; a checkpoint's scene is set to
// shear at `rate` at constant volume from the state it holds, the change of the homogeneous
// velocity field added to every grain.
Run run_once(const dem::System& loaded, bool from_checkpoint, uint64_t steps, double rate) {
  dem::System s = loaded;
  if (from_checkpoint) {
    dem::BoundaryRates rates;
    rates.shear = rate;
    dem::set_rates(s, rates, true);
  } else {
    s.cell.lees_edwards = true;
    s.cell.shear_rate = rate;
    s.initialize();
    s.add_affine_velocity(dem::Vec3::Zero(), rate);
  }
  uint64_t warm_up = 0;
  for (const uint64_t r0 = s.rebuild_count; s.rebuild_count == r0 && warm_up < steps; ++warm_up)
    s.run(1);
  // Contacts are counted between timed chunks, as the mean over the run.
  const uint64_t chunks = std::min<uint64_t>(20, std::max<uint64_t>(1, steps));
  double wall = 0.0, contact_sum = 0.0, pair_sum = 0.0;
  uint64_t done = 0;
  const uint64_t rebuilds0 = s.rebuild_count;
  for (uint64_t c = 0; c < chunks; ++c) {
    const uint64_t n = steps * (c + 1) / chunks - done;
    const auto t0 = std::chrono::steady_clock::now();
    s.run(n);
    wall += std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    done += n;
    contact_sum += static_cast<double>(active_contacts(s));
    pair_sum += static_cast<double>(s.pairs.size());
  }
  return {wall,    contact_sum / chunks,        pair_sum / chunks, s.rebuild_count - rebuilds0,
          warm_up, dem::pipeline::state_hash(s)};
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{
      "dem-bench: ns per particle-step and per contact-step on a shared packing or a stage's "
      "checkpoint"};
  std::string packing, checkpoint;
  uint64_t steps = 2000;
  int threads = 0, repeats = 3;
  bool json = false;
  // The skin that ran fastest in `make bench`'s sweep on N20000 (fewer pairs against more
  // rebuilds; README, Benchmark): 0.03 and 0.04 tie since separated pairs are mostly skipped.
  double rate = 10.0, skin_fraction = 0.03;
  std::string features = "full";
  std::string energy = "on";
  double dt_factor = 0.0;
  auto* packing_option = app.add_option("--packing", packing, "packing CSV (shared/bench format)");
  auto* checkpoint_option =
      app.add_option("--checkpoint", checkpoint,
                     "a stage's checkpoint (HDF5): its scene, time step and skin, sheared at "
                     "constant volume at --rate");
  packing_option->excludes(checkpoint_option);
  checkpoint_option->excludes(packing_option);
  app.add_option("--steps", steps, "time steps per repeat")->check(CLI::PositiveNumber);
  app.add_option("--threads", threads, "OpenMP threads (0 = default)")
      ->check(CLI::NonNegativeNumber);
  app.add_option("--repeats", repeats, "repeats; the median is reported")
      ->check(CLI::PositiveNumber);
  app.add_option("--rate", rate, "engineering shear rate gamma_dot (1/s)");
  auto* skin_option =
      app.add_option("--skin", skin_fraction,
                     "Verlet skin as a fraction of the mean grain diameter (default 0.03; with "
                     "--checkpoint, the checkpoint's)")
          ->check(CLI::NonNegativeNumber);
  app.add_option("--features", features,
                 "contact law: full | no-rolling | no-dashpots | plain (neither)")
      ->check(CLI::IsMember({"full", "no-rolling", "no-dashpots", "plain"}));
  app.add_option("--energy", energy, "energy ledger (boundary work and dissipation): on | off")
      ->check(CLI::IsMember({"on", "off"}));
  app.add_option("--dt-factor", dt_factor,
                 "time step as a fraction of the critical estimate (default: the shared "
                 "benchmark's dt = 0.2 sqrt(m_min/k_n); with --checkpoint, the checkpoint's)")
      ->check(CLI::NonNegativeNumber);
  std::string pair_sweep = "auto";
  app.add_option("--pair-sweep", pair_sweep,
                 "how a block of pairs is gone through: auto (by its live share) | dense | "
                 "sparse; the bits are the same")
      ->check(CLI::IsMember({"auto", "dense", "sparse"}));
  app.add_flag("--json", json, "print one JSON object instead of text");
  CLI11_PARSE(app, argc, argv);
  if (packing.empty() && checkpoint.empty()) {
    std::cerr << "dem-bench: give --packing or --checkpoint\n";
    return 2;
  }
  const bool from_checkpoint = !checkpoint.empty();
  const std::string input = from_checkpoint ? checkpoint : packing;

  try {
#ifdef _OPENMP
    if (threads > 0) omp_set_num_threads(threads);
    threads = omp_get_max_threads();
#else
    threads = 1;
#endif
    auto strip = [&](dem::Material& material) {
      if (features == "no-rolling" || features == "plain") material.mu_r = 0.0;
      if (features == "no-dashpots" || features == "plain") material.beta_n = material.beta_s = 0.0;
    };
    dem::System loaded;
    if (from_checkpoint) {
      // The stage's law, time step and skin, unless asked otherwise.
      loaded = dem::pipeline::read_checkpoint(checkpoint).system;
      strip(loaded.material);
      if (!skin_option->empty()) {
        // The restored list holds the pairs within the stored skin: list them again.
        loaded.numerics.skin = skin_fraction * dem::mean_grain_diameter(loaded.particles);
        loaded.rebuild();
      }
    } else {
      dem::Material material;  // Table 1
      strip(material);
      loaded = dem::pipeline::read_packing_csv(packing, material);
      loaded.numerics.skin = skin_fraction * dem::mean_grain_diameter(loaded.particles);
    }
    double r_min = 1e300;
    for (double r : loaded.particles.radius) r_min = std::min(r_min, r);
    const double m_min = dem::sphere_mass(r_min, loaded.material.density);
    loaded.numerics.track_energy = energy == "on";
    loaded.pair_sweep = pair_sweep == "dense"    ? dem::System::PairSweep::dense
                        : pair_sweep == "sparse" ? dem::System::PairSweep::sparse
                                                 : dem::System::PairSweep::by_live_share;
    const double critical = dem::critical_time_step(loaded);
    if (dt_factor > 0.0)
      loaded.numerics.dt = dt_factor * critical;
    else if (!from_checkpoint)
      loaded.numerics.dt = 0.2 * std::sqrt(m_min / loaded.material.kn);
    if (loaded.numerics.dt > critical)
      std::fprintf(stderr,
                   "dem-bench: note: dt = %.4g s is %.3f x the critical estimate %.4g s; the "
                   "timing holds, the dynamics may not be stable\n",
                   loaded.numerics.dt, loaded.numerics.dt / critical, critical);

    std::vector<double> per_particle, per_contact, walls;
    double contacts = 0, pairs = 0;
    std::string hash;
    uint64_t rebuilds = 0, warm_up_steps = 0;
    for (int r = 0; r < repeats; ++r) {
      const Run run = run_once(loaded, from_checkpoint, steps, rate);
      const double ns = run.wall_s * 1e9 / static_cast<double>(steps);
      per_particle.push_back(ns / loaded.particles.size());
      per_contact.push_back(ns / run.mean_contacts);
      walls.push_back(run.wall_s);
      contacts = run.mean_contacts;
      pairs = run.mean_pairs;
      if (r > 0 && run.state_hash != hash)
        throw std::runtime_error("repeat " + std::to_string(r) + " ended in another state (" +
                                 run.state_hash + " after " + hash + "): not reproducible");
      hash = run.state_hash;
      rebuilds = run.rebuilds;
      warm_up_steps = run.warm_up_steps;
    }
    const auto [pp_min, pp_max] = std::minmax_element(per_particle.begin(), per_particle.end());
    const auto [pc_min, pc_max] = std::minmax_element(per_contact.begin(), per_contact.end());
    if (json) {
      nlohmann::json out = {{"packing", input},
                            {"input_kind", from_checkpoint ? "checkpoint" : "packing"},
                            {"particles", loaded.particles.size()},
                            {"grains", loaded.particles.grain_count()},
                            {"features", features},
                            {"pair_sweep", pair_sweep},
                            {"ns_per_particle_step", median(per_particle)},
                            {"ns_per_particle_step_min", *pp_min},
                            {"ns_per_particle_step_max", *pp_max},
                            {"ns_per_contact_step", median(per_contact)},
                            {"ns_per_contact_step_min", *pc_min},
                            {"ns_per_contact_step_max", *pc_max},
                            {"contacts", contacts},
                            {"pairs", pairs},
                            {"state_hash", hash},
                            {"steps", steps},
                            {"repeats", repeats},
                            {"wall_s", median(walls)},
                            {"rebuilds", rebuilds},
                            {"warm_up_steps", warm_up_steps},
                            {"dt_s", loaded.numerics.dt},
                            {"critical_dt_s", critical},
                            {"energy_ledger", loaded.numerics.track_energy},
                            {"skin_m", loaded.numerics.skin},
                            {"threads", threads}};
      std::cout << out.dump(2) << "\n";
    } else {
      std::printf(
          "%s: %zu particles, %.0f contacts in %.0f listed pairs (mean), %llu steps x %d repeats, "
          "%d threads, "
          "features %s, energy ledger %s, %llu rebuilds, dt %.4g s (%.3f x critical)\n",
          input.c_str(), loaded.particles.size(), contacts, pairs,
          static_cast<unsigned long long>(steps), repeats, threads, features.c_str(),
          energy.c_str(), static_cast<unsigned long long>(rebuilds), loaded.numerics.dt,
          loaded.numerics.dt / critical);
      std::printf("  ns per particle-step: %.1f (min %.1f, max %.1f)\n", median(per_particle),
                  *pp_min, *pp_max);
      std::printf("  ns per contact-step:  %.1f (min %.1f, max %.1f)\n", median(per_contact),
                  *pc_min, *pc_max);
      std::printf("  wall time per repeat: %.3f s (after %llu untimed warm-up steps)\n",
                  median(walls), static_cast<unsigned long long>(warm_up_steps));
      std::printf("  state hash after the run: %s\n", hash.c_str());
    }
  } catch (const std::exception& e) {
    std::cerr << "dem-bench: " << e.what() << "\n";
    return 1;
  }
  return 0;
}
