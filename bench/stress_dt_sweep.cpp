// dem-stress-dt: time-step sweep on the shared 4,000-grain packing (issue 6, "Stress tests").
// For each factor f the packing is sheared (Lees-Edwards, 10 1/s, started as the affine field,
// Table 1 material, as tests/engine/scene_helpers.hpp sheared_bench_packing) at
// dt = f x critical_time_step for N steps, with the stability guard every 10 steps. The table
// tells where the integration turns unstable, and whether the guard stopped every unstable run
// before anything non-finite was written to the state. Exit status 1 when it did not.
#include <CLI/CLI.hpp>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <iostream>
#include <optional>
#include <string>
#include <vector>

#include "dem/measure.hpp"
#include "dem/pipeline/formats/packing_csv.hpp"
#include "dem/stability_guard.hpp"

namespace {

bool state_finite(const dem::System& s) {
  const dem::Particles& p = s.particles;
  for (size_t i = 0; i < p.size(); ++i)
    if (!p.x[i].allFinite() || !p.v[i].allFinite() || !p.w[i].allFinite() ||
        !p.force[i].allFinite() || !p.torque[i].allFinite())
      return false;
  return true;
}

double max_spin(const dem::System& s) {
  double m = 0.0;
  for (size_t i = 0; i < s.particles.size(); ++i)
    if (s.particles.is_grain(i)) m = std::max(m, s.particles.w[i].norm());
  return m;  // NaN-safe: a NaN spin never raises the maximum, state_finite reports it
}

struct Outcome {
  double factor, dt;
  std::optional<dem::GuardTrip> trip;
  uint64_t steps_run = 0;
  double max_w = 0.0;
  bool non_finite = false;  // at the trip or at the end
};

Outcome sweep_one(const dem::System& loaded, double factor, double critical, uint64_t steps,
                  double rate, uint64_t every) {
  dem::System s = loaded;
  Outcome out{factor, factor * critical, {}, 0, 0.0, false};
  s.numerics.dt = out.dt;
  s.add_affine_velocity(dem::Vec3::Zero(), rate);
  s.compute_forces();
  const dem::EnergyBaseline baseline = dem::energy_baseline(s);
  out.max_w = max_spin(s);
  for (uint64_t k = 0; k < steps; ++k) {
    if (k > 0) s.compute_forces();
    if (k % every == 0) {
      out.max_w = std::max(out.max_w, max_spin(s));
      out.trip = dem::check_stability(s, dem::GuardLimits{}, baseline);
      if (out.trip) break;
    }
    s.advance();
    ++out.steps_run;
  }
  if (!out.trip) {
    s.compute_forces();
    out.max_w = std::max(out.max_w, max_spin(s));
    out.trip = dem::check_stability(s, dem::GuardLimits{}, baseline);
  }
  out.non_finite = !state_finite(s) || (out.trip && out.trip->quantity.rfind("non-finite", 0) == 0);
  return out;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"dem-stress-dt: time-step sweep with the stability guard on a shared packing"};
  std::string packing = "../shared/bench/packing_N4000.csv";
  uint64_t steps = 2000, every = 10;
  double rate = 10.0;
  std::vector<double> factors = {0.05, 0.1, 0.25, 0.5, 0.75, 0.9, 1.0, 1.1, 1.25, 1.5};
  app.add_option("--packing", packing, "packing CSV (shared/bench format)");
  app.add_option("--steps", steps, "time steps per factor")->check(CLI::PositiveNumber);
  app.add_option("--every", every, "steps between guard checks")->check(CLI::PositiveNumber);
  app.add_option("--rate", rate, "engineering shear rate gamma_dot (1/s)");
  app.add_option("--factors", factors, "dt factors (x critical_time_step)");
  CLI11_PARSE(app, argc, argv);

  try {
    dem::Material material;  // Table 1
    dem::System loaded = dem::pipeline::read_packing_csv(packing, material);
    loaded.cell.lees_edwards = true;
    loaded.cell.shear_rate = rate;
    loaded.numerics.skin = 1e-5;
    loaded.numerics.dt = 1.0;  // placeholder: initialize() wants a positive step
    loaded.initialize();
    const double critical = dem::critical_time_step(loaded);
    std::printf(
        "dem-stress-dt: %s, %zu particles, Lees-Edwards shear %g 1/s, %llu steps per "
        "factor, guard every %llu steps, critical estimate %.6g s\n",
        packing.c_str(), loaded.particles.size(), rate, static_cast<unsigned long long>(steps),
        static_cast<unsigned long long>(every), critical);
    std::printf("%-7s %-12s %-12s %-10s %s\n", "factor", "dt (s)", "max |w|", "non-finite",
                "outcome");
    bool leaked = false;
    for (double f : factors) {
      const Outcome o = sweep_one(loaded, f, critical, steps, rate, every);
      std::string outcome = "stable";
      if (o.trip) {
        outcome = "guard trip at " + o.trip->message();
      }
      std::printf("%-7.3g %-12.5g %-12.5g %-10s %s\n", f, o.dt, o.max_w,
                  o.non_finite ? "YES" : "no", outcome.c_str());
      std::fflush(stdout);
      leaked = leaked || o.non_finite;
    }
    if (leaked) {
      std::fprintf(stderr,
                   "dem-stress-dt: a non-finite value reached the state before the "
                   "guard tripped\n");
      return 1;
    }
  } catch (const std::exception& e) {
    std::cerr << "dem-stress-dt: " << e.what() << "\n";
    return 2;
  }
  return 0;
}
