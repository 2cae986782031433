// dem-restitution: the two-grain collision oracles against the time step. For each damping
// ratio, pair of grain sizes, impact (head-on; oblique, with a tangential speed of half the
// normal one; rolling, the same with grain 2 spinning so that the contact point does not slide)
// and numerics.dt_factor it runs eight impacts that start at different places
// within a step (dem/impact.hpp) and prints, as a Markdown table, the steps a contact lasts
// and the worst error of the normal restitution against exp(-pi beta / sqrt(1 - beta^2)); for
// beta = 0 (frictionless, no rolling resistance) the worst error of the kinetic energy.
// docs/reliability.md holds its output.
#include <CLI/CLI.hpp>
#include <cstdio>
#include <string>
#include <vector>

#include "dem/impact.hpp"

int main(int argc, char** argv) {
  CLI::App app{"dem-restitution: two-grain restitution and energy against numerics.dt_factor"};
  std::vector<double> factors{0.2, 0.5, 0.8, 1.0};
  app.add_option("--dt-factors", factors, "fractions of the critical time step estimate");
  CLI11_PARSE(app, argc, argv);

  struct Pair {
    const char* name;
    double r1, r2;  // m
  };
  const Pair pairs[] = {{"0.14/0.14 mm", 7e-5, 7e-5},
                        {"0.18/0.18 mm", 9e-5, 9e-5},
                        {"0.23/0.23 mm", 1.15e-4, 1.15e-4},
                        {"0.14/0.23 mm", 7e-5, 1.15e-4}};
  std::printf("| beta | grains | impact |");
  for (double f : factors) std::printf(" %.1f |", f);
  std::printf("\n|---|---|---|");
  for (size_t i = 0; i < factors.size(); ++i) std::printf("---|");
  std::printf("\n");
  for (double beta : {0.45, 0.1, 0.0}) {
    dem::Material m;
    m.beta_n = m.beta_s = beta;
    if (beta == 0.0) m.mu = m.mu_r = 0.0;  // nothing but the spring takes energy
    for (const Pair& p : pairs) {
      for (const char* kind : {"head-on", "oblique", "rolling"}) {
        std::printf("| %.2f | %s | %s |", beta, p.name, kind);
        for (double f : factors) {
          dem::Impact c;
          c.r1 = p.r1;
          c.r2 = p.r2;
          if (kind[0] != 'h') c.v_tangential = 0.05;
          // Rolling: grain 2 spins so that its contact point moves with grain 1's surface.
          if (kind[0] == 'r') c.spin = c.v_tangential / c.r2;
          c.dt_factor = f;
          const dem::ImpactSpread s =
              dem::impact_over_phases(m, c, beta > 0 ? dem::theory_restitution(beta) : 1.0);
          const double error = beta > 0 ? s.worst_error : s.worst_energy_error;
          std::printf(" %.2f %% (%d) |", 100.0 * error, s.steps);
        }
        std::printf("\n");
      }
    }
  }
  std::printf(
      "\nEach cell: the worst |e / e_theory - 1| over eight starting phases (beta = 0: the "
      "worst |E_after / E_before - 1|), and the steps the contact lasts.\n");
  return 0;
}
