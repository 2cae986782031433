#include "dem/pipeline/configuration/config.hpp"

#include <gtest/gtest.h>

#include <unistd.h>
#include <filesystem>
#include <fstream>
#include <functional>
#include <limits>
#include <string>

namespace {

using dem::pipeline::ConfigError;
using nlohmann::json;
namespace pl = dem::pipeline;

// The smallest valid experiment: the required keys only.
json minimal_config() {
  return json::parse(R"({
    "name": "unit",
    "material": {},
    "specimen": {"n_grains": 100},
    "cyclic": {"strain_rate": 2.0},
    "monotonic": {"strain_rate": 1.0}
  })");
}

// Runs action, expects a ConfigError whose one-line message holds every fragment.
void expect_error(const std::function<void()>& action, const std::vector<std::string>& fragments) {
  try {
    action();
    ADD_FAILURE() << "no error; expected one with '" << (fragments.empty() ? "" : fragments[0])
                  << "'";
  } catch (const ConfigError& e) {
    const std::string message = e.what();
    EXPECT_EQ(message.find('\n'), std::string::npos) << message;
    for (const std::string& fragment : fragments)
      EXPECT_NE(message.find(fragment), std::string::npos)
          << "message: " << message << "\nmissing: " << fragment;
  }
}

void expect_resolve_error(const json& config, const std::vector<std::string>& fragments) {
  expect_error([&] { pl::resolve(config, "test.json"); }, fragments);
}

json with(json config, const std::string& pointer, json value) {
  config[json::json_pointer(pointer)] = std::move(value);
  return config;
}

class ConfigFiles : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = std::filesystem::temp_directory_path() /
           ("dem_config_test_" + std::to_string(::getpid()) + "_" +
            ::testing::UnitTest::GetInstance()->current_test_info()->name());
    std::filesystem::create_directories(dir_);
  }
  void TearDown() override { std::filesystem::remove_all(dir_); }
  std::string write(const std::string& name, const std::string& text) {
    const auto path = dir_ / name;
    std::ofstream(path, std::ios::binary) << text;
    return path.string();
  }
  std::filesystem::path dir_;
};

TEST(ConfigDefaults, MinimalConfigGetsEveryKeyOfTheSchema) {
  const json resolved = pl::resolve(minimal_config());
  for (const pl::KeySpec& spec : pl::experiment_schema().keys())
    EXPECT_NO_THROW(pl::value_at(resolved, spec.key)) << spec.key;
  EXPECT_EQ(pl::number_at(resolved, "material.density"), 2656.0);
  EXPECT_EQ(pl::number_at(resolved, "numerics.dt_factor"), 0.8);
  EXPECT_FALSE(pl::flag_at(resolved, "numerics.force_dt"));
  EXPECT_EQ(pl::integer_at(resolved, "numerics.sample_interval"), 1000);
  EXPECT_EQ(pl::numbers_at(resolved, "specimen.diameters"),
            (std::vector<double>{1.4e-4, 1.8e-4, 2.3e-4}));
  EXPECT_EQ(pl::number_at(resolved, "consolidation.p_target"), 1e5);
  EXPECT_EQ(pl::number_at(resolved, "reconsolidation.gain"), 0.3);
  EXPECT_EQ(pl::integer_at(resolved, "reconsolidation.max_steps"), 50000000);
  EXPECT_EQ(pl::numbers_at(resolved, "consolidation.record_pressures"),
            (std::vector<double>{50000, 100000}));
  EXPECT_EQ(pl::number_at(resolved, "cyclic.csr"), 0.25);
  EXPECT_EQ(pl::integer_at(resolved, "cyclic.cycles"), 10);
  EXPECT_EQ(pl::strings_at(resolved, "branches.names"),
            (std::vector<std::string>{"b", "c", "d", "e"}));
  EXPECT_EQ(pl::number_at(resolved, "monotonic.max_strain"), 0.1);
  EXPECT_EQ(pl::integer_at(resolved, "run.steps"), 1000);
  EXPECT_EQ(pl::string_at(resolved, "name"), "unit");
}

TEST(ConfigDefaults, EveryKeyHasADocWithUnits) {
  for (const pl::KeySpec& spec : pl::experiment_schema().keys()) {
    EXPECT_FALSE(spec.doc.empty()) << spec.key;
    if (spec.type != pl::ValueType::object) {
      EXPECT_NE(spec.doc.find('('), std::string::npos) << spec.key << ": units in parentheses";
    }
  }
  const std::string table = pl::experiment_schema().reference();
  for (const pl::KeySpec& spec : pl::experiment_schema().keys())
    EXPECT_NE(table.find("`" + spec.key + "`"), std::string::npos) << spec.key;
}

TEST(ConfigDefaults, MaterialDefaultsAreThePaperValues) {
  const dem::Material m = pl::material_from(pl::resolve(minimal_config()));
  const dem::Material paper;
  EXPECT_EQ(m.density, paper.density);
  EXPECT_EQ(m.kn, paper.kn);
  EXPECT_EQ(m.ks, paper.ks);
  EXPECT_EQ(m.mu, paper.mu);
  EXPECT_EQ(m.mu_r, paper.mu_r);
  EXPECT_EQ(m.beta_n, paper.beta_n);
  EXPECT_EQ(m.beta_s, paper.beta_s);
  EXPECT_EQ(m.dashpot_mode, paper.dashpot_mode);
}

TEST(ConfigUnknownKeys, NestedTypoNamesTheKeyAndSuggestsTheNearest) {
  expect_resolve_error(
      with(minimal_config(), "/material/mu_rr", 0.3),
      {"test.json: unknown key 'material.mu_rr'", "(did you mean 'material.mu_r'?)"});
}

TEST(ConfigUnknownKeys, MisspeltRequiredKeyIsReportedAsTheTypo) {
  json config = minimal_config();
  config["specimen"].erase("n_grains");
  config["specimen"]["n_grain"] = 10;
  expect_resolve_error(config,
                       {"unknown key 'specimen.n_grain'", "did you mean 'specimen.n_grains'?"});
}

TEST(ConfigUnknownKeys, FarKeyGetsNoSuggestion) {
  try {
    pl::resolve(with(minimal_config(), "/completely_unrelated", 1));
    FAIL();
  } catch (const ConfigError& e) {
    EXPECT_NE(std::string(e.what()).find("unknown key 'completely_unrelated'"), std::string::npos);
    EXPECT_EQ(std::string(e.what()).find("did you mean"), std::string::npos);
  }
}

TEST(ConfigUnknownKeys, KeyInTheWrongSectionPointsToTheRightOne) {
  expect_resolve_error(with(minimal_config(), "/specimen/density", 2000.0),
                       {"unknown key 'specimen.density'", "did you mean 'material.density'?"});
}

TEST(ConfigUnknownKeys, DottedMemberNamesAreRejected) {
  json config = minimal_config();
  config["material.kn"] = 1.0;
  expect_resolve_error(config, {"unknown key 'material.kn'", "nested objects"});
}

TEST(ConfigUnknownKeys, MemberOfAScalarKeyIsUnknown) {
  expect_resolve_error(with(minimal_config(), "/numerics/threads", json{{"x", 1}}),
                       {"key 'numerics.threads' must be an integer, got object"});
}

TEST(ConfigTypes, StringNaNWhereANumberIsExpected) {
  expect_resolve_error(with(minimal_config(), "/material/kn", "NaN"),
                       {"key 'material.kn' must be a number, got string \"NaN\""});
  expect_resolve_error(with(minimal_config(), "/material/kn", "Infinity"),
                       {"key 'material.kn' must be a number, got string \"Infinity\""});
}

TEST(ConfigTypes, EachTypeNamesExpectedAndActual) {
  expect_resolve_error(with(minimal_config(), "/numerics/force_dt", 1),
                       {"key 'numerics.force_dt' must be a boolean", "got integer 1"});
  expect_resolve_error(with(minimal_config(), "/name", 5),
                       {"key 'name' must be a string, got integer 5"});
  expect_resolve_error(with(minimal_config(), "/material", 3),
                       {"key 'material' must be an object", "got integer 3"});
  expect_resolve_error(
      with(minimal_config(), "/specimen/diameters", json::array({1e-4, "a", 2e-4})),
      {"key 'specimen.diameters[1]' must be a number, got string \"a\""});
  expect_resolve_error(with(minimal_config(), "/specimen/diameters", 1e-4),
                       {"key 'specimen.diameters' must be an array of numbers, got number"});
  expect_resolve_error(with(minimal_config(), "/branches/names", json::array({"b", 1, "d", "e"})),
                       {"key 'branches.names[1]' must be a string, got integer 1"});
  expect_resolve_error(with(minimal_config(), "/material/mu", nullptr),
                       {"key 'material.mu' must be a number, got null"});
  expect_resolve_error(json::array({1, 2}), {"must be a JSON object, got array"});
}

TEST(ConfigTypes, IntegersGivenAsIntegralNumbersAreAccepted) {
  const json resolved = pl::resolve(with(minimal_config(), "/specimen/n_grains", 3.0));
  EXPECT_TRUE(resolved["specimen"]["n_grains"].is_number_integer());
  EXPECT_EQ(pl::integer_at(resolved, "specimen.n_grains"), 3);
  expect_resolve_error(with(minimal_config(), "/specimen/n_grains", 3.5),
                       {"key 'specimen.n_grains' must be an integer, got number 3.5"});
  // A number key given as an integer is stored as a double.
  const json kn = pl::resolve(with(minimal_config(), "/material/kn", 40000))["material"]["kn"];
  EXPECT_TRUE(kn.is_number_float());
}

TEST(ConfigRanges, OutOfRangeNamesKeyValueAndRule) {
  expect_resolve_error(with(minimal_config(), "/material/kn", -1),
                       {"key 'material.kn' = -1 is out of range: must be > 0"});
  expect_resolve_error(with(minimal_config(), "/material/ks", -0.5),
                       {"key 'material.ks' = -0.5 is out of range: must be >= 0"});
  expect_resolve_error(with(minimal_config(), "/material/beta_n", 1.0),
                       {"key 'material.beta_n' = 1 is out of range: must be in [0, 1)"});
  expect_resolve_error(with(minimal_config(), "/material/dashpot_mode", 4),
                       {"key 'material.dashpot_mode' = 4 is out of range: must be in [0, 3]"});
  expect_resolve_error(with(minimal_config(), "/numerics/dt_factor", 0),
                       {"key 'numerics.dt_factor' = 0 is out of range: must be in (0, 2]"});
  expect_resolve_error(with(minimal_config(), "/numerics/sample_interval", 0),
                       {"key 'numerics.sample_interval' = 0", "must be >= 1"});
  expect_resolve_error(
      with(minimal_config(), "/specimen/diameters", json::array({1e-4, -1e-4, 2e-4})),
      {"key 'specimen.diameters[1]' = -0.0001 is out of range: must be > 0"});
  expect_resolve_error(with(minimal_config(), "/specimen/diameters", json::array({1e-4, 2e-4})),
                       {"key 'specimen.diameters' must have 3 elements, got 2"});
  expect_resolve_error(
      with(minimal_config(), "/branches/residual_strains", json::array({-3, -2, -1, 2.8})),
      {"key 'branches.residual_strains[0]' = -3", "in [-1, 1]"});
}

TEST(ConfigRanges, HugeNumbersAreOutOfRangeWhereAMaxIsGiven) {
  expect_resolve_error(with(minimal_config(), "/numerics/dt_factor", 1e308),
                       {"key 'numerics.dt_factor' = 1e+308 is out of range: must be in (0, 2]"});
  expect_resolve_error(with(minimal_config(), "/specimen/n_grains", 1e308),
                       {"key 'specimen.n_grains' = 1e+308 is out of range"});
  expect_resolve_error(with(minimal_config(), "/numerics/seed", 1e308),
                       {"key 'numerics.seed' = 1e+308", "64-bit"});
  expect_resolve_error(with(minimal_config(), "/numerics/seed", 18446744073709551615ull),
                       {"key 'numerics.seed' = 18446744073709551615", "64-bit"});
  expect_resolve_error(with(minimal_config(), "/material/mu", -1e308),
                       {"key 'material.mu' = -1e+308 is out of range: must be >= 0"});
  // Unbounded above: 1e308 is a valid (if silly) stiffness.
  EXPECT_NO_THROW(pl::resolve(with(minimal_config(), "/material/kn", 1e308)));
}

TEST(ConfigMissing, RequiredKeysAndSectionsAreNamed) {
  json config = minimal_config();
  config.erase("name");
  expect_resolve_error(config, {"test.json: missing required key 'name'"});

  config = minimal_config();
  config["specimen"].erase("n_grains");
  expect_resolve_error(config, {"missing required key 'specimen.n_grains'"});

  config = minimal_config();
  config.erase("material");
  expect_resolve_error(config, {"missing required section 'material'"});

  config = minimal_config();
  config.erase("cyclic");
  expect_resolve_error(config, {"missing section 'cyclic'", "'cyclic.strain_rate'"});

  config = minimal_config();
  config["monotonic"] = json::object();
  expect_resolve_error(config, {"missing required key 'monotonic.strain_rate'"});
}

TEST(ConfigCrossRules, DtFactorAboveOneNeedsForceDt) {
  const json fast = with(minimal_config(), "/numerics/dt_factor", 1.5);
  expect_resolve_error(fast, {"'numerics.dt_factor' = 1.5", "'numerics.force_dt'"});
  EXPECT_NO_THROW(pl::resolve(with(fast, "/numerics/force_dt", true)));
  EXPECT_NO_THROW(pl::resolve(with(minimal_config(), "/numerics/dt_factor", 1.0)));
}

TEST(ConfigCrossRules, MassFractionsSumToOne) {
  expect_resolve_error(
      with(minimal_config(), "/specimen/mass_fractions", json::array({0.5, 0.5, 0.1})),
      {"'specimen.mass_fractions' sums to 1.1"});
  EXPECT_NO_THROW(pl::resolve(
      with(minimal_config(), "/specimen/mass_fractions", json::array({0.2, 0.3, 0.5}))));
}

TEST(ConfigCrossRules, BranchListsMatchAndNamesAreFileSafe) {
  expect_resolve_error(
      with(minimal_config(), "/branches/names", json::array({"b", "c"})),
      {"'branches.residual_strains' (4 elements)", "'branches.names' (2 elements)"});
  expect_resolve_error(with(minimal_config(), "/branches/names", json::array({"b", "c", "b", "e"})),
                       {"'branches.names[2]'", "repeats"});
  expect_resolve_error(
      with(minimal_config(), "/branches/names", json::array({"b", "../c", "d", "e"})),
      {"'branches.names[1]'"});
  const json two = with(with(minimal_config(), "/branches/names", json::array({"x", "y"})),
                        "/branches/residual_strains", json::array({-0.01, 0.01}));
  EXPECT_NO_THROW(pl::resolve(two));
}

TEST(ConfigCrossRules, AModulusCurveNeedsTwoDistinctAmplitudes) {
  expect_resolve_error(
      with(minimal_config(), "/modulus", json{{"strain_amplitudes", json::array({1e-4, 1e-4})}}),
      {"'modulus.strain_amplitudes'", "at least two distinct", "has 1"});
  expect_resolve_error(with(minimal_config(), "/cyclic/control", "strains"),
                       {"'cyclic.control'", "stress", "strain"});
  EXPECT_NO_THROW(pl::resolve(
      with(minimal_config(), "/modulus", json{{"strain_amplitudes", json::array({1e-4, 1e-3})}})));
}

TEST(ConfigParse, SyntaxErrorNamesFileLineAndColumn) {
  expect_error([] { pl::parse_json_text("{\n  \"name\": \"x\",\n  oops\n}", "cfg.json"); },
               {"cfg.json:3:3: invalid JSON"});
  expect_error([] { pl::parse_json_text("{\"a\": 1,\n\"b\": [1,2", "cfg.json"); },
               {"cfg.json:2:10: invalid JSON", "unexpected end of input"});
  expect_error([] { pl::parse_json_text("", "empty.json"); }, {"empty.json:1:1: invalid JSON"});
}

TEST(ConfigParse, InvalidUtf8IsAnErrorOnOnePrintableLine) {
  for (const std::string& text :
       {std::string("{\"name\": \"\xff\"}"), std::string("{\"\xc3\x28\": 1}"),
        std::string("{\"a\": \"\xed\xa0\x80\"}"), std::string("{\"a\": \x80}")}) {
    try {
      pl::parse_json_text(text, "bad.json");
      ADD_FAILURE() << "accepted invalid UTF-8";
    } catch (const ConfigError& e) {
      const std::string message = e.what();
      EXPECT_NE(message.find("bad.json:1:"), std::string::npos) << message;
      for (unsigned char c : message) EXPECT_TRUE(c >= 0x20 && c < 0x7f) << message;
    }
  }
}

TEST(ConfigParse, DeepNestingIsRefusedWithoutRecursion) {
  const std::string deep = std::string(100000, '[') + std::string(100000, ']');
  expect_error([&] { pl::parse_json_text(deep, "deep.json"); },
               {"deep.json:1:65: JSON nested deeper than 64 levels"});
  // Brackets inside strings do not count.
  const std::string in_string = "{\"name\": \"" + std::string(1000, '[') + "\"}";
  EXPECT_NO_THROW(pl::parse_json_text(in_string, "ok.json"));
}

TEST(ConfigParse, NumberOverflowIsAnError) {
  expect_error([] { pl::parse_json_text("{\"kn\": 1e400}", "big.json"); },
               {"big.json: invalid JSON", "overflow"});
}

TEST(ConfigParse, ErrorMessagesAreOneLine) {
  const ConfigError e("first\nsecond\tthird\x01");
  EXPECT_STREQ(e.what(), "first\\x0asecond\\x09third\\x01");
}

TEST_F(ConfigFiles, FileErrorsNameThePath) {
  const std::string missing = (dir_ / "missing.json").string();
  expect_error([&] { pl::read_json_file(missing); }, {missing + ": cannot open"});
  expect_error([&] { pl::read_json_file(dir_.string()); }, {"is a directory"});
  const std::string broken = write("broken.json", "{\n\"name\": \"x\",\n}");
  expect_error([&] { pl::load_experiment(broken); }, {broken + ":3:1: invalid JSON"});
  const std::string typo = write("typo.json", with(minimal_config(), "/material/mu_rr", 1).dump());
  expect_error([&] { pl::load_experiment(typo); },
               {typo + ": unknown key 'material.mu_rr'", "did you mean 'material.mu_r'?"});
}

TEST_F(ConfigFiles, LoadExperimentAppliesOverridesInOrder) {
  const std::string path = write("exp.json", minimal_config().dump(2));
  const json resolved =
      pl::load_experiment(path, {"material.mu=0.5", "run.steps=7", "material.mu=0.6"});
  EXPECT_EQ(pl::number_at(resolved, "material.mu"), 0.6);
  EXPECT_EQ(pl::integer_at(resolved, "run.steps"), 7);
  expect_error([&] { pl::load_experiment(path, {"numerics.dt_factor=1.5"}); },
               {"with --set overrides", "'numerics.force_dt'"});
}

TEST(ConfigOverrides, SetsNumbersStringsArraysAndWholeSections) {
  json config = minimal_config();
  pl::apply_override(config, "material.mu=0.5");
  pl::apply_override(config, "name=\"renamed\"");
  pl::apply_override(config, "specimen.diameters=[1e-4,2e-4,3e-4]");
  pl::apply_override(config, "run={\"steps\": 5}");
  pl::apply_override(config, "numerics.force_dt=true");
  pl::apply_override(config, "numerics.dt_factor=1.2");
  const json resolved = pl::resolve(config);
  EXPECT_EQ(pl::number_at(resolved, "material.mu"), 0.5);
  EXPECT_EQ(pl::string_at(resolved, "name"), "renamed");
  EXPECT_EQ(pl::numbers_at(resolved, "specimen.diameters"),
            (std::vector<double>{1e-4, 2e-4, 3e-4}));
  EXPECT_EQ(pl::integer_at(resolved, "run.steps"), 5);
  EXPECT_EQ(pl::number_at(resolved, "numerics.dt_factor"), 1.2);
}

TEST(ConfigOverrides, ErrorsNameTheOverride) {
  json config = minimal_config();
  expect_error([&] { pl::apply_override(config, "material.mu_rr=0.3"); },
               {"override 'material.mu_rr=0.3': unknown key 'material.mu_rr'",
                "did you mean 'material.mu_r'?"});
  expect_error([&] { pl::apply_override(config, "name=abc"); },
               {"override 'name=abc'", "invalid JSON", "needs quotes"});
  expect_error([&] { pl::apply_override(config, "material.kn=-1"); },
               {"override 'material.kn=-1': key 'material.kn' = -1 is out of range: must be > 0"});
  expect_error([&] { pl::apply_override(config, "numerics.threads=2.5"); },
               {"override 'numerics.threads=2.5': key 'numerics.threads' must be an integer"});
  expect_error([&] { pl::apply_override(config, "material.kn=\"NaN\""); },
               {"key 'material.kn' must be a number, got string \"NaN\""});
  expect_error([&] { pl::apply_override(config, "material.kn"); }, {"expected dotted.key=JSON"});
  expect_error([&] { pl::apply_override(config, "material.kn="); },
               {"override 'material.kn=':1:1: invalid JSON"});
  EXPECT_EQ(config, minimal_config()) << "a failed override leaves the configuration alone";
}

TEST(ConfigOverrides, UnknownMemberInAnOverriddenSectionFailsAtResolve) {
  json config = minimal_config();
  pl::apply_override(config, "run={\"stepz\": 5}");
  expect_resolve_error(config, {"unknown key 'run.stepz'", "did you mean 'run.steps'?"});
}

TEST(ConfigOverrides, CannotDescendIntoANonObject) {
  json config = minimal_config();
  config["material"] = 5;
  expect_error([&] { pl::apply_override(config, "material.kn=1"); },
               {"cannot set 'material.kn'", "'material' is integer 5"});
}

// Every key set away from its default, in the types the resolver produces.
json full_config() {
  return json::parse(R"({
    "name": "full",
    "material": {"density": 2600.0, "kn": 4.0e4, "ks": 2.0e4, "mu": 0.5, "mu_r": 0.1,
                 "beta_n": 0.2, "beta_s": 0.3, "dashpot_mode": 3},
    "numerics": {"dt_factor": 1.5, "force_dt": true, "density_scaling": 10.0,
                 "max_inertial_number": 2e-3, "skin_fraction": 0.2, "sample_interval": 50,
                 "threads": 4, "share_cores": true, "max_overlap_fraction": 0.25, "seed": 42,
                 "max_energy_creation": 0.25, "guard_interval": 10,
                 "energy_closure_warning": 0.05},
    "specimen": {"n_grains": 2000, "diameters": [1e-4, 2e-4, 3e-4],
                 "mass_fractions": [0.25, 0.25, 0.5], "void_ratio": 0.8, "aspect": 2.0,
                 "generation_mu": 0.1, "generation_mu_r": 0.05, "generation_pressure": 1e4,
                 "friction_onset_void_ratio": 0.9, "frictionless_rate_factor": 4.0,
                 "generation_target": "pressure", "relax_steps": 20000,
                 "wall_pebble_diameter": 2e-4, "walls": false},
    "consolidation": {"p_target": 2e5, "tolerance": 1e-2, "max_strain_rate": 0.5, "gain": 0.5,
                      "unbalanced_ratio": 1e-3, "hold_steps": 10, "max_steps": 1000,
                      "record_pressures": [1e5], "zero_shear_stress": true},
    "reconsolidation": {"p_target": 3e5, "tolerance": 2e-2, "max_strain_rate": 0.25,
                        "gain": 1.0, "unbalanced_ratio": 2e-3, "hold_steps": 0,
                        "max_steps": 1, "record_pressures": [], "zero_shear_stress": false},
    "cyclic": {"csr": 0.1, "cycles": 3, "strain_rate": 5.0, "max_strain": 0.05,
               "stop_at_liquefaction": true, "end": "residual_strain",
               "end_strain": -0.05, "max_cycles": 12, "rate_mode": "inertial", "samples_per_cycle": 64,
               "target_inertial_number": 5e-5, "rate_floor_pressure": 2e3,
               "control": "strain", "strain_amplitude": 2e-4, "liquefied_strain_rate": 2.5},
    "branches": {"residual_strains": [-0.01, 0.01], "names": ["neg", "pos"]},
    "monotonic": {"strain_rate": 3.0, "max_strain": 0.3, "rate_mode": "inertial",
                  "target_inertial_number": 5e-5, "rate_floor_pressure": 2e3},
    "modulus": {"strain_amplitudes": [1e-5, 1e-3], "cycles": 2, "cycle_period_s": 0.01},
    "run": {"steps": 0}
  })");
}

TEST(ConfigRoundTrip, FullConfigResolvesToItselfAndSurvivesText) {
  const json full = full_config();
  const json resolved = pl::resolve(full);
  EXPECT_EQ(resolved, full);
  EXPECT_EQ(pl::resolve(resolved), resolved);
  const json reparsed = pl::parse_json_text(resolved.dump(2), "dumped");
  EXPECT_EQ(pl::resolve(reparsed), resolved);
  // The minimal config resolves to a fixed point too.
  const json minimal = pl::resolve(minimal_config());
  EXPECT_EQ(pl::resolve(pl::parse_json_text(minimal.dump(), "dumped")), minimal);
}

TEST(ConfigRoundTrip, MaterialFromReadsEveryCoefficient) {
  const dem::Material m = pl::material_from(pl::resolve(full_config()));
  EXPECT_EQ(m.density, 2600.0);
  EXPECT_EQ(m.kn, 4.0e4);
  EXPECT_EQ(m.ks, 2.0e4);
  EXPECT_EQ(m.mu, 0.5);
  EXPECT_EQ(m.mu_r, 0.1);
  EXPECT_EQ(m.beta_n, 0.2);
  EXPECT_EQ(m.beta_s, 0.3);
  EXPECT_EQ(m.dashpot_mode, dem::DashpotMode::no_tension_slip_cut);
}

TEST(ConfigAccessors, WrongOrMissingKeysAreNamed) {
  const json resolved = pl::resolve(minimal_config());
  expect_error([&] { pl::value_at(resolved, "material.nope"); }, {"no key 'material.nope'"});
  expect_error([&] { pl::integer_at(resolved, "material.kn"); },
               {"'material.kn' is number", "expected an integer"});
  expect_error([&] { pl::string_at(resolved, "run"); }, {"'run' is object"});
  expect_error([] { pl::material_from(json::object()); }, {"no key 'material.density'"});
}

TEST(SchemaFacility, AllowedStringsAndDeclarationRules) {
  pl::Schema schema;
  schema.add("mode", pl::ValueType::string, "solver mode (text)")
      .one_of({"fast", "exact"})
      .default_to("fast");
  schema.add("box", pl::ValueType::object, "box section");
  schema.add("box.size", pl::ValueType::number, "edge (m)").greater_than(0).less_than(1).require();
  EXPECT_THROW(schema.add("nothere.key", pl::ValueType::number, "x"), std::logic_error);
  EXPECT_THROW(schema.add("mode.sub", pl::ValueType::number, "x"), std::logic_error);
  EXPECT_THROW(schema.add("box.size", pl::ValueType::number, "x"), std::logic_error);

  const json ok = schema.resolve(json{{"box", {{"size", 0.5}}}});
  EXPECT_EQ(ok["mode"], "fast");
  expect_error(
      [&] {
        schema.resolve(json{{"mode", "slow"}, {"box", {{"size", 0.5}}}}, "s");
      },
      {"s: key 'mode' = string \"slow\" is out of range: must be one of 'fast', 'exact'"});
  expect_error(
      [&] {
        schema.resolve(json{{"box", {{"size", 1.0}}}}, "s");
      },
      {"key 'box.size' = 1 is out of range: must be in (0, 1)"});
  expect_error([&] { schema.resolve(json::object(), "s"); },
               {"missing section 'box' (it holds the required key 'box.size')"});
  EXPECT_EQ(schema.suggest("box.sise"), "box.size");
  EXPECT_EQ(schema.suggest("mood"), "mode");
  EXPECT_EQ(schema.suggest("zzzzzzz"), std::nullopt);
}

// The node of a dotted key inside a JSON Schema made by Schema::json_schema().
const json& schema_node(const json& schema, const std::string& dotted_key) {
  const json* node = &schema;
  std::size_t start = 0;
  while (true) {
    const std::size_t dot = dotted_key.find('.', start);
    node = &node->at("properties").at(dotted_key.substr(start, dot - start));
    if (dot == std::string::npos) return *node;
    start = dot + 1;
  }
}

TEST(ConfigJsonSchema, RangesTypesChoicesAndLengthsMirrorTheSchema) {
  const json schema = pl::experiment_schema().json_schema();
  EXPECT_EQ(schema["$schema"], "https://json-schema.org/draft/2020-12/schema");
  EXPECT_EQ(schema["type"], "object");

  const json& kn = schema_node(schema, "material.kn");
  EXPECT_EQ(kn["type"], "number");
  EXPECT_EQ(kn["exclusiveMinimum"], 0);
  EXPECT_FALSE(kn.contains("minimum"));
  EXPECT_EQ(kn["default"], 3.3e4);
  EXPECT_NE(kn["description"].get<std::string>().find("(N/m)"), std::string::npos);
  const json& beta_n = schema_node(schema, "material.beta_n");
  EXPECT_EQ(beta_n["minimum"], 0);
  EXPECT_EQ(beta_n["exclusiveMaximum"], 1);

  const json& n_grains = schema_node(schema, "specimen.n_grains");
  EXPECT_EQ(n_grains["type"], "integer");
  EXPECT_EQ(n_grains["minimum"], 1);
  EXPECT_EQ(n_grains["maximum"], 1000000000);
  EXPECT_FALSE(n_grains.contains("default"));
  // resolve() keeps integers in int64, so an unbounded integer key is bounded by it.
  EXPECT_EQ(schema_node(schema, "numerics.seed")["maximum"],
            std::numeric_limits<std::int64_t>::max());

  EXPECT_EQ(schema_node(schema, "cyclic.rate_mode")["enum"], json::array({"fixed", "inertial"}));
  const json& diameters = schema_node(schema, "specimen.diameters");
  EXPECT_EQ(diameters["type"], "array");
  EXPECT_EQ(diameters["minItems"], 3);
  EXPECT_EQ(diameters["maxItems"], 3);
  EXPECT_EQ(diameters["items"], json({{"type", "number"}, {"exclusiveMinimum", 0}}));
  const json& strains = schema_node(schema, "branches.residual_strains");
  EXPECT_FALSE(strains.contains("minItems"));
  EXPECT_EQ(strains["items"]["minimum"], -1);
  EXPECT_EQ(strains["items"]["maximum"], 1);
}

TEST(ConfigJsonSchema, RequiredListsIncludeSectionsThatHoldARequiredKey) {
  const json schema = pl::experiment_schema().json_schema();
  EXPECT_EQ(schema["required"],
            json::array({"name", "material", "specimen", "cyclic", "monotonic"}));
  EXPECT_EQ(schema_node(schema, "specimen")["required"], json::array({"n_grains"}));
  EXPECT_EQ(schema_node(schema, "cyclic")["required"], json::array({"strain_rate"}));
  EXPECT_FALSE(schema_node(schema, "material").contains("required"));
  EXPECT_FALSE(schema_node(schema, "numerics").contains("required"));
  EXPECT_EQ(schema_node(schema, "numerics")["default"], json::object());
}

TEST(ConfigJsonSchema, EverySectionRefusesUnknownKeys) {
  const json schema = pl::experiment_schema().json_schema();
  EXPECT_EQ(schema["additionalProperties"], false);
  for (const pl::KeySpec& spec : pl::experiment_schema().keys()) {
    const json& node = schema_node(schema, spec.key);
    EXPECT_EQ(node["description"], spec.doc) << spec.key;
    if (spec.type == pl::ValueType::object) {
      EXPECT_EQ(node["type"], "object") << spec.key;
      EXPECT_EQ(node["additionalProperties"], false) << spec.key;
    } else {
      EXPECT_FALSE(node.contains("properties")) << spec.key;
    }
  }
}

TEST(ConfigJsonSchema, DefaultsAreWhatResolveFillsIn) {
  const json schema = pl::experiment_schema().json_schema();
  const json resolved = pl::resolve(minimal_config());
  std::size_t compared = 0;
  for (const pl::KeySpec& spec : pl::experiment_schema().keys()) {
    const json& node = schema_node(schema, spec.key);
    if (!node.contains("default") || spec.type == pl::ValueType::object) continue;
    EXPECT_EQ(node["default"], pl::value_at(resolved, spec.key)) << spec.key;
    // The same JSON type too: an integer key's default is no 0.0.
    EXPECT_EQ(node["default"].type(), pl::value_at(resolved, spec.key).type()) << spec.key;
    ++compared;
  }
  EXPECT_GT(compared, 50u);
}

TEST(ConfigJsonSchema, DescriptionStatesTheRulesAcrossKeys) {
  const std::string description = pl::experiment_schema().json_schema()["description"];
  EXPECT_NE(description.find("SI units"), std::string::npos);
  EXPECT_NE(description.find("rules across keys that this schema cannot express"),
            std::string::npos);
  for (const char* key : {"numerics.force_dt", "specimen.mass_fractions", "branches.names",
                          "numerics.max_inertial_number"})
    EXPECT_NE(description.find(key), std::string::npos) << key;
}

TEST(SchemaFacility, JsonSchemaOfStringArraysNestedSectionsAndIntegers) {
  pl::Schema schema;
  schema.describe("Solver", "settings of a solver");
  schema.add("tags", pl::ValueType::string_array, "labels (text)")
      .one_of({"a", "b"})
      .elements(2)
      .default_to(json::array({"a", "b"}));
  schema.add("outer", pl::ValueType::object, "outer section");
  schema.add("outer.inner", pl::ValueType::object, "inner section");
  schema.add("outer.inner.count", pl::ValueType::integer, "count (count)")
      .greater_than(-5)
      .require();
  const json out = schema.json_schema();
  EXPECT_EQ(out["title"], "Solver");
  EXPECT_EQ(out["description"], "settings of a solver");
  EXPECT_EQ(out["properties"]["tags"]["items"],
            json({{"type", "string"}, {"enum", json::array({"a", "b"})}}));
  EXPECT_EQ(out["properties"]["tags"]["minItems"], 2);
  EXPECT_EQ(out["required"], json::array({"outer"}));
  const json& inner = schema_node(out, "outer.inner");
  EXPECT_EQ(schema_node(out, "outer")["required"], json::array({"inner"}));
  EXPECT_EQ(inner["required"], json::array({"count"}));
  const json& count = schema_node(out, "outer.inner.count");
  EXPECT_EQ(count["exclusiveMinimum"], -5);
  EXPECT_FALSE(count.contains("minimum"));
  EXPECT_EQ(count["maximum"], std::numeric_limits<std::int64_t>::max());
  expect_error(
      [&] {
        schema.resolve(json{{"outer", json::object()}}, "s");
      },
      {"missing section 'outer.inner'"});
}

TEST(ConfigReference, TableReadsAsTypeMeaningDefaultRule) {
  const std::string table = pl::experiment_schema().reference();
  EXPECT_EQ(table.rfind("| key | type | meaning (unit) | default | rule |\n", 0), 0u);
  EXPECT_NE(table.find("| `material.beta_n` | number | normal critical damping ratio "
                       "(dimensionless) | `0.45` | in [0, 1) |\n"),
            std::string::npos);
  EXPECT_NE(table.find("| `specimen` | section | "), std::string::npos);
  EXPECT_NE(table.find("| `specimen.n_grains` | integer | "), std::string::npos);
  EXPECT_NE(table.find("| `specimen.diameters` | array of 3 numbers | the three grain diameters, "
                       "small to large (m) | `[0.00014, 0.00018, 0.00023]` | > 0 |"),
            std::string::npos);
  EXPECT_NE(table.find("| `cyclic.rate_mode` | string | "), std::string::npos);
  EXPECT_NE(table.find("| `\"fixed\"` | one of 'fixed', 'inertial' |"), std::string::npos);
  // "<name>" would be an HTML tag to a Markdown renderer, and '|' would end the cell.
  EXPECT_NE(table.find("runs/\\<name>/"), std::string::npos);
  EXPECT_NE(table.find("\\|gamma_zx\\|"), std::string::npos);
  // A section that holds a required key cannot be left out, so it reads as required.
  for (const char* section : {"specimen", "cyclic", "monotonic"}) {
    const std::size_t row = table.find(std::string("| `") + section + "` |");
    ASSERT_NE(row, std::string::npos) << section;
    const std::string line = table.substr(row, table.find('\n', row) - row);
    EXPECT_NE(line.find("| required |"), std::string::npos) << line;
  }
  EXPECT_NE(table.find("\nRules across keys"), std::string::npos);
  EXPECT_NE(table.find("\n- 'specimen.mass_fractions' sum to 1"), std::string::npos);
}

}  // namespace
