#include "dem/pipeline/configuration/experiment_schema.hpp"

#include <algorithm>
#include <cmath>
#include <set>

#include "config_text.hpp"
#include "dem/material.hpp"
#include "dem/pipeline/configuration/config_override.hpp"
#include "dem/pipeline/configuration/json_text.hpp"
#include "dem/pipeline/formats/number_text.hpp"
#include "dem/time_step.hpp"

namespace dem::pipeline {

using nlohmann::json;
using namespace config_text;

namespace {

void add_consolidation_section(Schema& s, const std::string& section, const std::string& doc,
                               bool zero_shear_stress) {
  s.add(section, ValueType::object, doc);
  s.add(section + ".p_target", ValueType::number, "target mean stress p (Pa)")
      .greater_than(0)
      .default_to(1e5);
  s.add(section + ".tolerance", ValueType::number,
        "relative tolerance |sigma_ii/p_target - 1| that every axis must reach (dimensionless)")
      .greater_than(0)
      .default_to(5e-3);
  s.add(section + ".max_strain_rate", ValueType::number,
        "largest servo strain rate of a cell axis or the wall gap (1/s)")
      .greater_than(0)
      .default_to(1.0);
  s.add(section + ".gain", ValueType::number,
        "servo gain alpha: fraction of the stress error corrected per control step "
        "(dimensionless)")
      .greater_than(0)
      .at_most(1)
      .default_to(0.3);
  s.add(section + ".unbalanced_ratio", ValueType::number,
        "equilibrium criterion: mean unbalanced force / mean contact force (dimensionless)")
      .greater_than(0)
      .default_to(1e-4);
  s.add(section + ".hold_steps", ValueType::integer,
        "steps the stress and equilibrium criteria must hold before the stage ends (steps)")
      .at_least(0)
      .default_to(2000);
  s.add(section + ".max_steps", ValueType::integer,
        "safety stop: the stage fails after this many steps (steps)")
      .at_least(1)
      .default_to(50000000);
  s.add(section + ".record_pressures", ValueType::number_array,
        "mean stresses passed on the way to p_target at which the state is recorded (Pa)")
      .greater_than(0)
      .default_to(json::array({50000.0, 100000.0}));
  s.add(section + ".zero_shear_stress", ValueType::boolean,
        "true: the servo also shears the walls in x until |tau_zx| is within tolerance times "
        "p_target, an isotropic stress state; false: the walls hold their shear offset and "
        "tau_zx stays what the input state carries (boolean)")
      .default_to(zero_shear_stress);
}

// The shear-rate control of a constant-volume shear section (monotonic, cyclic), read by
// shear_rate_control() in stage_settings.cpp.
void add_rate_control_keys(Schema& s, const std::string& section) {
  s.add(section + ".rate_mode", ValueType::string,
        "how the shear rate is set (text): 'fixed' at strain_rate; 'inertial' every "
        "numerics.sample_interval steps from the sampled p' so that the inertial number "
        "I = rate d sqrt(rho/max(p', rate_floor_pressure)) (d the mean grain diameter, rho the "
        "scaled density) stays at target_inertial_number, never above strain_rate")
      .one_of({"fixed", "inertial"})
      .default_to("fixed");
  s.add(section + ".target_inertial_number", ValueType::number,
        "inertial number kept by rate_mode 'inertial'; at most numerics.max_inertial_number "
        "(dimensionless)")
      .greater_than(0)
      .default_to(1e-4);
  s.add(section + ".rate_floor_pressure", ValueType::number,
        "floor on p' in rate_mode 'inertial': below it the rate stays at the rate for this p', "
        "so a liquefied specimen is still sheared (Pa)")
      .greater_than(0)
      .default_to(1e3);
}

// Branch names end up in file names (recon_<name>.h5), so they are kept to a safe alphabet.
bool is_file_name_safe(const std::string& name) {
  if (name.empty()) return false;
  return std::all_of(name.begin(), name.end(), [](char c) {
    return (c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || (c >= '0' && c <= '9') || c == '_' ||
           c == '-';
  });
}

Schema build_experiment_schema() {
  Schema s;
  s.describe("DEM experiment configuration",
             "One experiment of the DEM pipeline, read by dem-specimen, dem-consolidate, "
             "dem-cyclic, dem-shear and dem-run: every quantity in SI units (each key's "
             "description gives its unit in parentheses), unknown keys refused.");
  const dem::Material paper;  // the paper's Table 1 values are the defaults
  s.add("name", ValueType::string, "experiment name, used for runs/<name>/ (text)").require();

  s.add("material", ValueType::object, "contact-law coefficients (rolling-resistance linear)")
      .require();
  s.add("material.density", ValueType::number, "grain density (kg/m^3)")
      .greater_than(0)
      .default_to(paper.density);
  s.add("material.kn", ValueType::number, "normal contact stiffness k_n (N/m)")
      .greater_than(0)
      .default_to(paper.kn);
  s.add("material.ks", ValueType::number, "shear contact stiffness k_s (N/m)")
      .at_least(0)
      .default_to(paper.ks);
  s.add("material.mu", ValueType::number, "sliding friction coefficient (dimensionless)")
      .at_least(0)
      .default_to(paper.mu);
  s.add("material.mu_r", ValueType::number,
        "rolling friction coefficient, 0 switches rolling resistance off (dimensionless)")
      .at_least(0)
      .default_to(paper.mu_r);
  s.add("material.beta_n", ValueType::number, "normal critical damping ratio (dimensionless)")
      .at_least(0)
      .less_than(1)
      .default_to(paper.beta_n);
  s.add("material.beta_s", ValueType::number, "shear critical damping ratio (dimensionless)")
      .at_least(0)
      .less_than(1)
      .default_to(paper.beta_s);
  s.add("material.dashpot_mode", ValueType::integer,
        "dashpot limits (PFC dp_mode): 0 always on, 1 no tensile normal force, 2 shear "
        "dashpot off while sliding, 3 both")
      .at_least(0)
      .at_most(3)
      .default_to(0);

  s.add("numerics", ValueType::object, "time step, density scaling, neighbour search, threads");
  s.add("numerics.dt_factor", ValueType::number,
        "time step as a fraction of the critical estimate; a law with friction below 0.1 runs "
        "at min(dt_factor, 0.4 exp(1.65 beta_n)), the weakly damped collapse's accurate step; "
        "above 1 needs force_dt (dimensionless)")
      .greater_than(0)
      .at_most(2)
      .default_to(dem::default_dt_factor);
  s.add("numerics.force_dt", ValueType::boolean,
        "allow dt_factor above 1 (beyond the stability estimate; for tests of the estimate)")
      .default_to(false);
  s.add("numerics.density_scaling", ValueType::number,
        "factor on every mass and inertia, 1 = none (dimensionless)")
      .greater_than(0)
      .default_to(1.0);
  s.add("numerics.max_inertial_number", ValueType::number,
        "quasi-static limit on the inertial number I = rate D50 sqrt(rho/p) (dimensionless)")
      .greater_than(0)
      .default_to(1e-3);
  s.add("numerics.skin_fraction", ValueType::number,
        "Verlet skin as a fraction of the mean grain diameter (dimensionless)")
      .at_least(0)
      .default_to(0.1);
  s.add("numerics.sample_interval", ValueType::integer,
        "steps between two samples of the time series (steps)")
      .at_least(1)
      .default_to(1000);
  s.add("numerics.threads", ValueType::integer, "worker threads, 0 = all cores (count)")
      .at_least(0)
      .default_to(0);
  s.add("numerics.share_cores", ValueType::boolean,
        "share this machine's cores with the stages running beside this one (make -j): each "
        "second the stage takes cores / running stages threads, at most numerics.threads "
        "(0: no cap); under Slurm the job's CPUs are its share")
      .default_to(false);
  s.add("numerics.max_overlap_fraction", ValueType::number,
        "guard: a run fails when an overlap exceeds this fraction of the smaller radius "
        "(dimensionless)")
      .greater_than(0)
      .at_most(1)
      .default_to(0.5);
  s.add("numerics.max_energy_creation", ValueType::number,
        "guard: a run fails when kinetic + strain energy exceeds its start + boundary work - "
        "dissipation by more than this fraction of max(start + |boundary work|, strain "
        "energy) (dimensionless)")
      .greater_than(0)
      .default_to(0.5);
  s.add("numerics.energy_closure_warning", ValueType::number,
        "energy balance closure (change of kinetic + strain energy + heat - boundary work, over "
        "the boundary work) above which a stage warns and the report flags it (dimensionless)")
      .greater_than(0)
      .default_to(0.02);
  s.add("numerics.guard_interval", ValueType::integer,
        "steps between two stability checks; the last step of a stage is always checked "
        "(steps)")
      .at_least(1)
      .default_to(100);
  s.add("numerics.seed", ValueType::integer, "seed of the random generator (integer)")
      .at_least(0)
      .default_to(1);

  s.add("specimen", ValueType::object, "generation of the specimen (dem-specimen)");
  s.add("specimen.n_grains", ValueType::integer,
        "number of grains (count; engine indices are 32-bit)")
      .require()
      .at_least(1)
      .at_most(1e9);
  s.add("specimen.diameters", ValueType::number_array,
        "the three grain diameters, small to large (m)")
      .greater_than(0)
      .elements(3)
      .default_to(json::array({1.4e-4, 1.8e-4, 2.3e-4}));
  s.add("specimen.mass_fractions", ValueType::number_array,
        "solid mass fraction of each diameter, summing to 1 (dimensionless)")
      .at_least(0)
      .elements(3)
      .default_to(json::array({1.0 / 3.0, 1.0 / 3.0, 1.0 / 3.0}));
  s.add("specimen.void_ratio", ValueType::number,
        "target void ratio e0 of the generated specimen, before consolidation (dimensionless)")
      .greater_than(0)
      .default_to(0.743);
  s.add("specimen.aspect", ValueType::number, "specimen height / width, Lz / Lx (dimensionless)")
      .greater_than(0)
      .default_to(1.0);
  s.add("specimen.generation_mu", ValueType::number,
        "sliding friction while the specimen is generated (dimensionless)")
      .at_least(0)
      .default_to(0.0);
  s.add("specimen.generation_mu_r", ValueType::number,
        "rolling friction while the specimen is generated (dimensionless)")
      .at_least(0)
      .default_to(0.0);
  s.add("specimen.friction_onset_void_ratio", ValueType::number,
        "void ratio down to which the gas is compressed without friction (mu = mu_r = 0); "
        "generation_mu and generation_mu_r act from there on, so that this key sets the "
        "density at which the frictional network forms and generation_mu how it forms; 0: "
        "friction from the start (dimensionless)")
      .at_least(0)
      .default_to(0.0);
  s.add("specimen.frictionless_rate_factor", ValueType::number,
        "factor on the compression rate while the gas is frictionless (above "
        "friction_onset_void_ratio); a faster gas is hotter when friction switches on and jams "
        "with fewer contacts, so the factor is part of the generation's calibration "
        "(dimensionless)")
      .greater_than(0)
      .at_most(100)
      .default_to(1.0);
  s.add("specimen.relax_steps", ValueType::integer,
        "time steps of constant-volume relaxation after the compression of generation_target "
        "'void_ratio' (count)")
      .at_least(0)
      .default_to(20000);
  s.add("specimen.generation_target", ValueType::string,
        "where the generation's compression stops (text): 'void_ratio' at specimen.void_ratio "
        "(a frictionless gas there is not jammed); 'pressure' when the jammed packing carries "
        "specimen.generation_pressure in equilibrium (the consolidation section's servo settings), "
        "its e set by specimen.generation_mu")
      .one_of({"void_ratio", "pressure"})
      .default_to("void_ratio");
  s.add("specimen.generation_pressure", ValueType::number,
        "mean stress that sets the generation's compression rate through "
        "numerics.max_inertial_number and, with generation_target 'pressure', where it stops; "
        "with 'void_ratio', 20 times it that stays with the cell held is a jam, an error (Pa)")
      .greater_than(0)
      .default_to(5e3);
  s.add("specimen.wall_pebble_diameter", ValueType::number,
        "diameter of the bonded particles that make the rough walls (m)")
      .greater_than(0)
      .default_to(1.8e-4);
  s.add("specimen.walls", ValueType::boolean,
        "rigid rough walls at top and bottom (true, the paper) or a fully periodic cell (false)")
      .default_to(true);

  add_consolidation_section(s, "consolidation",
                            "isotropic consolidation of the specimen (dem-consolidate)", false);
  add_consolidation_section(
      s, "reconsolidation",
      "reconsolidation of each branch state to isotropic stress (dem-consolidate --section "
      "reconsolidation)",
      true);

  s.add("cyclic", ValueType::object,
        "constant-volume cyclic simple shear, stress- or strain-controlled (dem-cyclic)");
  s.add("cyclic.control", ValueType::string,
        "what reverses the shear (text): 'stress' at tau = +-CSR p0, the liquefaction test; "
        "'strain' at gamma_zx = +-strain_amplitude about the start strain, each cycle measured "
        "for the secant modulus, damping ratio and pore pressure ratio (modulus and damping "
        "curves)")
      .one_of({"stress", "strain"})
      .default_to("stress");
  s.add("cyclic.strain_amplitude", ValueType::number,
        "single amplitude gamma_a of engineering shear strain at which control 'strain' "
        "reverses (fraction)")
      .greater_than(0)
      .at_most(0.5)
      .default_to(1e-4);
  s.add("cyclic.csr", ValueType::number,
        "cyclic stress ratio CSR = tau_amp / p0, p0 the mean stress at the start "
        "(dimensionless)")
      .greater_than(0)
      .default_to(0.25);
  s.add("cyclic.cycles", ValueType::integer,
        "number of loading cycles; with control 'strain', of measured loops after the first "
        "quarter cycle (count)")
      .at_least(1)
      .default_to(10);
  s.add("cyclic.strain_rate", ValueType::number,
        "engineering shear strain rate d(gamma_zx)/dt (1/s)")
      .require()
      .greater_than(0);
  s.add("cyclic.liquefied_strain_rate", ValueType::number,
        "strain rate from initial liquefaction (the first check with p' < 0.05 p0) to the end "
        "of the stage, and of the branch shears from [a] (1/s); in rate_mode 'inertial' the "
        "cap there; 0: cyclic.strain_rate throughout. The liquefied half-cycles travel far at "
        "p' near 0, where the viscous forces set the path, so that part of the stage has a rate "
        "of its own to check")
      .at_least(0)
      .default_to(0.0);
  s.add("cyclic.max_strain", ValueType::number,
        "strain limit of control 'stress': a half-cycle also ends when |gamma_zx| reaches "
        "this, as the double-amplitude limit of a laboratory test (fraction)")
      .greater_than(0)
      .default_to(0.2);
  s.add("cyclic.samples_per_cycle", ValueType::integer,
        "extra samples, besides every numerics.sample_interval steps: one whenever tau has "
        "changed by 3 CSR p0 / samples_per_cycle or gamma_zx by 3 max_strain / "
        "samples_per_cycle (control 'strain': 3 strain_amplitude / samples_per_cycle) since "
        "the last sample, so that a cycle has at least this many samples whether the specimen "
        "is stiff or flows; 0: none (count)")
      .at_least(0)
      .at_most(100000)
      .default_to(0);
  s.add("cyclic.end", ValueType::string,
        "where control 'stress' ends (text): 'cycles' at tau = 0 after cyclic.cycles cycles "
        "(the paper's protocol); 'residual_strain' after initial liquefaction, at the first "
        "tau = 0 after a reversal at -tau_amp where gamma_zx is at or below cyclic.end_strain "
        "(the paper's [a] as a state), or after cyclic.max_cycles cycles if that never comes")
      .one_of({"cycles", "residual_strain"})
      .default_to("cycles");
  s.add("cyclic.end_strain", ValueType::number,
        "with end 'residual_strain': the engineering shear strain at or below which tau = 0 "
        "after a reversal at -tau_amp ends the stage (fraction; -0.036, the near edge of the "
        "paper's -5.1 +- 1.5 %)")
      .at_least(-1)
      .less_than(0)
      .default_to(-0.036);
  s.add("cyclic.max_cycles", ValueType::integer,
        "with end 'residual_strain': the cycles after which the stage ends at tau = 0 all the "
        "same, its summary's end then 'max_cycles' (count)")
      .at_least(1)
      .default_to(40);
  s.add("cyclic.stop_at_liquefaction", ValueType::boolean,
        "end the stage at initial liquefaction, the first check with p' < 0.05 p0, instead of "
        "after the cycles (true or false)")
      .default_to(false);
  add_rate_control_keys(s, "cyclic");

  s.add("branches", ValueType::object,
        "states a..e: shear from the cyclic end state to each residual strain (dem-shear)");
  // Limited to [-1, 1] so that a strain written in percent (-3 for -3 %) is caught.
  s.add("branches.residual_strains", ValueType::number_array,
        "target shear strain gamma_zx of each branch (fraction, -0.03 = -3 %)")
      .at_least(-1)
      .at_most(1)
      .default_to(json::array({-0.03, -0.02, -0.01, 0.028}));
  s.add("branches.names", ValueType::string_array,
        "name of each branch, used in file names (letters, digits, _ and -)")
      .default_to(json::array({"b", "c", "d", "e"}));

  s.add("monotonic", ValueType::object, "monotonic simple shear in + and - x (dem-shear)");
  s.add("monotonic.strain_rate", ValueType::number,
        "engineering shear strain rate d(gamma_zx)/dt (1/s)")
      .require()
      .greater_than(0);
  s.add("monotonic.max_strain", ValueType::number,
        "shear strain |gamma_zx| at which the test ends (fraction)")
      .greater_than(0)
      .default_to(0.1);
  add_rate_control_keys(s, "monotonic");

  s.add("modulus", ValueType::object,
        "modulus-reduction and damping curves: strain-controlled cycles of dem-cyclic at each "
        "amplitude from the consolidated state (make modulus-curve)");
  s.add("modulus.strain_amplitudes", ValueType::number_array,
        "single amplitudes gamma_a of engineering shear strain, each a branch; G_max is the "
        "smallest one's modulus (fraction)")
      .greater_than(0)
      .at_most(0.5)
      .default_to(json::array({1e-5, 2.7e-5, 7.2e-5, 1.9e-4, 5.2e-4, 1.4e-3, 3.7e-3, 1e-2}));
  s.add("modulus.cycles", ValueType::integer, "measured cycles at each amplitude (count)")
      .at_least(1)
      .default_to(3);
  s.add("modulus.cycle_period_s", ValueType::number,
        "duration of one cycle, the same at every amplitude, so that the strain rate is "
        "4 gamma_a / period; 0: 4 max(strain_amplitudes) / cyclic.strain_rate, the largest "
        "amplitude at the cyclic stage's rate (s)")
      .at_least(0)
      .default_to(0.0);

  s.add("run", ValueType::object, "free dynamics (dem-run)");
  s.add("run.steps", ValueType::integer, "steps when --steps is not given (steps)")
      .at_least(0)
      .default_to(1000);

  s.add_rule(
      "'numerics.dt_factor' above 1 needs 'numerics.force_dt' = true",
      [](const json& r) -> std::optional<std::string> {
        const double factor = r["numerics"]["dt_factor"].get<double>();
        if (factor > 1.0 && !r["numerics"]["force_dt"].get<bool>())
          return "key 'numerics.dt_factor' = " + format_number(factor) +
                 " exceeds the critical time step estimate (1); set 'numerics.force_dt' = true to "
                 "allow it";
        return std::nullopt;
      });
  // The inertial mode's rate is judged by its target, not by check_quasi_static's strain_rate
  // (only a cap there), so the quasi-static limit is checked here.
  s.add_rule(
      "in 'cyclic' and 'monotonic', 'rate_mode' = 'inertial' needs "
      "'target_inertial_number' <= 'numerics.max_inertial_number'",
      [](const json& r) -> std::optional<std::string> {
        const double limit = r["numerics"]["max_inertial_number"].get<double>();
        for (const char* section : {"cyclic", "monotonic"}) {
          const json& sec = r[section];
          const double target = sec["target_inertial_number"].get<double>();
          if (sec["rate_mode"].get<std::string>() == "inertial" && target > limit)
            return std::string("key '") + section +
                   ".target_inertial_number' = " + format_number(target) +
                   " exceeds 'numerics.max_inertial_number' = " + format_number(limit);
        }
        return std::nullopt;
      });
  s.add_rule("'specimen.mass_fractions' sum to 1 (within 1e-9)",
             [](const json& r) -> std::optional<std::string> {
               double sum = 0.0;
               for (const json& f : r["specimen"]["mass_fractions"]) sum += f.get<double>();
               if (std::abs(sum - 1.0) > 1e-9)
                 return "key 'specimen.mass_fractions' sums to " + format_number(sum) +
                        ", must sum to 1 (within 1e-9)";
               return std::nullopt;
             });
  s.add_rule(
      "'branches.residual_strains' and 'branches.names' have equal lengths; the names "
      "are distinct, each non-empty letters, digits, '_' or '-'",
      [](const json& r) -> std::optional<std::string> {
        const json& strains = r["branches"]["residual_strains"];
        const json& names = r["branches"]["names"];
        if (strains.size() != names.size())
          return "keys 'branches.residual_strains' (" + std::to_string(strains.size()) +
                 " elements) and 'branches.names' (" + std::to_string(names.size()) +
                 " elements) must have equal lengths";
        std::set<std::string> seen;
        for (std::size_t i = 0; i < names.size(); ++i) {
          const std::string& name = names[i].get_ref<const std::string&>();
          if (!is_file_name_safe(name))
            return "key 'branches.names[" + std::to_string(i) + "]' = \"" + name +
                   "\" must be non-empty letters, digits, '_' or '-'";
          if (!seen.insert(name).second)
            return "key 'branches.names[" + std::to_string(i) + "]' = \"" + name +
                   "\" repeats an earlier name";
        }
        return std::nullopt;
      });
  // G_max is measured at the smallest amplitude and checked against the next one.
  s.add_rule("'modulus.strain_amplitudes' holds at least two distinct amplitudes",
             [](const json& r) -> std::optional<std::string> {
               std::set<double> distinct;
               for (const json& a : r["modulus"]["strain_amplitudes"])
                 distinct.insert(a.get<double>());
               if (distinct.size() < 2)
                 return "key 'modulus.strain_amplitudes' must hold at least two distinct "
                        "amplitudes, has " +
                        std::to_string(distinct.size());
               return std::nullopt;
             });
  return s;
}

}  // namespace

const Schema& experiment_schema() {
  static const Schema schema = build_experiment_schema();
  return schema;
}

json resolve(const json& config, std::string_view source) {
  return experiment_schema().resolve(config, source);
}

json load_experiment(const std::string& path, const std::vector<std::string>& overrides) {
  json config = read_json_file(path);
  if (!config.is_object())
    fail(path, "the configuration must be a JSON object, got " + describe_value(config));
  for (const std::string& assignment : overrides) apply_override(config, assignment);
  return resolve(config, overrides.empty() ? path : path + " with --set overrides");
}

}  // namespace dem::pipeline
