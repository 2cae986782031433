// dem-run: free dynamics for a number of steps with the boundaries held at rest.
#include <cstdio>

#include "dem/pipeline/runtime/loading_loop.hpp"

using namespace dem;
using namespace dem::pipeline;

namespace {

void free_run(StageRun& run) {
  System& s = run.system;
  apply_numerics(run);
  const LoopSettings numerics = loop_settings(run.config);
  const uint64_t steps = run.arguments["steps"].get<uint64_t>();
  LoadingLoop loop(run, numerics, "run",
                   run.carried.strain_reference_m.value_or(shear_displacement(s)));
  set_rates(s, BoundaryRates{}, true);
  for (uint64_t n = 0; n < steps; ++n) {
    loop.compute_forces();
    if (n + 1 == steps) loop.sample();
    if (n % 1000 == 0) loop.progress().update(double(n) / steps, "step " + std::to_string(n));
    loop.advance();
  }
  loop.finish();
  run.output_kind = run.input->extras.kind;
  run.summary = {{"steps", steps}};
}

}  // namespace

int main(int argc, char** argv) {
  StageSpec spec;
  spec.executable = "dem-run";
  spec.protocol = free_run;
  return stage_main(argc, argv, spec);
}
