// Random mutations of a valid experiment file: every case must end in success or in a
// ConfigError with a one-line printable message; nothing else may escape, nothing may crash.
#include <unistd.h>

#include <gtest/gtest.h>

#include <cctype>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <functional>
#include <iostream>
#include <iterator>
#include <limits>
#include <random>
#include <sstream>
#include <string>
#include <typeinfo>
#include <utility>
#include <vector>

#include "dem/pipeline/configuration/config.hpp"
#include "scenes.hpp"

namespace {

using dem::pipeline::ConfigError;
using nlohmann::json;
namespace pl = dem::pipeline;

const char* const kValidConfig = R"({
  "name": "fuzz",
  "material": {"density": 2656, "kn": 3.3e4, "ks": 1.65e4, "mu": 0.36, "mu_r": 0.25,
               "beta_n": 0.45, "beta_s": 0.45, "dashpot_mode": 0},
  "numerics": {"dt_factor": 0.8, "force_dt": false, "density_scaling": 1, "threads": 2,
               "sample_interval": 100, "seed": 7},
  "specimen": {"n_grains": 400, "diameters": [1.4e-4, 1.8e-4, 2.3e-4],
               "mass_fractions": [0.25, 0.25, 0.5], "walls": true},
  "consolidation": {"p_target": 1e5, "record_pressures": [5e4, 1e5]},
  "reconsolidation": {"p_target": 1e5, "hold_steps": 10},
  "cyclic": {"csr": 0.2, "cycles": 2, "strain_rate": 10},
  "branches": {"residual_strains": [-0.03, 0.028], "names": ["b", "e"]},
  "monotonic": {"strain_rate": 10, "max_strain": 0.05},
  "run": {"steps": 10}
})";

using Rng = std::mt19937_64;

using dem::pipeline::test::pick;

void collect_pointers(const json& node, const json::json_pointer& at,
                      std::vector<json::json_pointer>& out) {
  if (node.is_object()) {
    for (auto it = node.begin(); it != node.end(); ++it) {
      out.push_back(at / it.key());
      collect_pointers(*it, at / it.key(), out);
    }
  } else if (node.is_array()) {
    for (std::size_t i = 0; i < node.size(); ++i) {
      out.push_back(at / i);
      collect_pointers(node[i], at / i, out);
    }
  }
}

json::json_pointer random_pointer(const json& config, Rng& rng) {
  std::vector<json::json_pointer> pointers;
  collect_pointers(config, json::json_pointer(), pointers);
  return pointers[pick(rng, pointers.size())];
}

json strange_value(Rng& rng) {
  switch (pick(rng, 20)) {
    case 0:
      return 1e308;
    case 1:
      return -1e308;
    case 2:
      return -1;
    case 3:
      return 0;
    case 4:
      return -0.0;
    case 5:
      return 1e-308;
    case 6:
      return "NaN";
    case 7:
      return "Infinity";
    case 8:
      return "-Infinity";
    case 9:
      return 3.5;
    case 10:
      return 18446744073709551615ull;
    case 11:
      return std::numeric_limits<std::int64_t>::min();
    case 12:
      return 9.3e18;
    case 13:
      return nullptr;
    case 14:
      return true;
    case 15:
      return "text";
    case 16:
      return json::array({1, "x", nullptr});
    case 17:
      return json::object({{"inner", 1}});
    case 18:
      return json::array();
    default:
      return 1.0;
  }
}

std::string random_key(Rng& rng) {
  static const char* const names[] = {"mu_rr",   "kn ",
                                      "",        ".",
                                      "a.b",     "n_grain",
                                      "density", "strain_rate",
                                      "\n",      "\xc3\xa9t\xc3\xa9",
                                      "x"};
  return names[pick(rng, std::size(names))];
}

void mutate_tree(json& config, Rng& rng) {
  const json::json_pointer at = random_pointer(config, rng);
  switch (pick(rng, 5)) {
    case 0: {  // delete
      json& parent = config[at.parent_pointer()];
      if (parent.is_object())
        parent.erase(at.back());
      else if (parent.is_array() && !parent.empty())
        parent.erase(parent.size() - 1);
      break;
    }
    case 1: {  // unknown key in a random object
      json& target = config[at].is_object() ? config[at] : config[at.parent_pointer()];
      if (target.is_object()) target[random_key(rng)] = strange_value(rng);
      break;
    }
    case 2:  // type change or a strange number
    case 3:
      config[at] = strange_value(rng);
      break;
    default: {  // replace a whole section with a scalar or an array
      auto section = config.begin();
      std::advance(section, pick(rng, config.size()));
      *section = strange_value(rng);
      break;
    }
  }
}

std::string nested(std::size_t depth, bool balanced) {
  return std::string(depth, '[') + std::string(balanced ? depth : depth / 2, ']');
}

void mutate_text(std::string& text, Rng& rng) {
  if (text.empty()) return;
  const std::size_t at = pick(rng, text.size() + 1);
  switch (pick(rng, 6)) {
    case 0:  // truncate
      text.resize(at);
      break;
    case 1: {  // invalid UTF-8: a stray byte, an overlong form, a cut sequence, a surrogate
      static const char* const bad[] = {"\xff", "\xc0\x80",     "\xe2\x82",
                                        "\x80", "\xed\xa0\x80", "\xf8\x88\x80\x80\x80"};
      text.insert(at, bad[pick(rng, std::size(bad))]);
      break;
    }
    case 2:  // flip a byte
      if (at < text.size()) text[at] = static_cast<char>(text[at] ^ (1 << pick(rng, 8)));
      break;
    case 3: {  // a deep nest where a value was
      const std::size_t colon = text.find(':', at);
      if (colon != std::string::npos) {
        static const std::size_t depths[] = {60, 65, 1000, 10000, 100000};
        text.insert(colon + 1, nested(depths[pick(rng, std::size(depths))], pick(rng, 2) == 0));
      }
      break;
    }
    case 4:  // control characters and NUL
      text.insert(at, std::string("\0\x01\n", 3));
      break;
    default:  // harmless whitespace: must still parse
      text.insert(text.find(',') + 1, " \n\t");
      break;
  }
}

// Cases per fuzz test: 10^4 per input class, the practice of the most trusted codes.
constexpr int kTrials = 10000;

std::string random_override(Rng& rng) {
  const auto& keys = pl::experiment_schema().keys();
  std::string key = keys[pick(rng, keys.size())].key;
  if (pick(rng, 4) == 0) key += random_key(rng);
  static const char* const values[] = {"0.5",      "-1",   "\"NaN\"", "abc",  "",
                                       "[1,2,3]",  "{}",   "1e400",   "true", "\"\xff\"",
                                       "[[[[[[[[", "null", "3.0"};
  std::string assignment = key + "=" + values[pick(rng, std::size(values))];
  if (pick(rng, 10) == 0) assignment = key;  // no '='
  if (pick(rng, 10) == 0) assignment += std::string(100, '[');
  return assignment;
}

// Replaces one number of the text by a spelling JSON does not have (NaN, Infinity, hex) or by
// one beyond the double or the 64-bit integer range.
void mutate_number_token(std::string& text, Rng& rng) {
  std::vector<std::pair<std::size_t, std::size_t>> numbers;  // (start, length)
  for (std::size_t i = 0; i < text.size();) {
    const bool starts = (text[i] == '-' || std::isdigit(static_cast<unsigned char>(text[i]))) &&
                        (i == 0 || std::string_view(":[, ").find(text[i - 1]) != std::string::npos);
    if (!starts) {
      ++i;
      continue;
    }
    const std::size_t end = text.find_first_of(",]} \n", i);
    numbers.emplace_back(i, (end == std::string::npos ? text.size() : end) - i);
    i = end == std::string::npos ? text.size() : end;
  }
  if (numbers.empty()) return;
  static const char* const spellings[] = {"NaN",
                                          "-NaN",
                                          "nan",
                                          "Infinity",
                                          "-Infinity",
                                          "inf",
                                          "1e400",
                                          "-1e400",
                                          "1e-400",
                                          "123456789012345678901234567890",
                                          "-99999999999999999999",
                                          "18446744073709551616",
                                          "9223372036854775808",
                                          "-9223372036854775809",
                                          "0x10",
                                          "1_000",
                                          "01",
                                          "+1",
                                          ".5",
                                          "5.",
                                          "1e",
                                          "--1",
                                          "4.9e-324",
                                          "2.2250738585072014e-308",
                                          "-0",
                                          "1E+2"};
  const auto [start, length] = numbers[pick(rng, numbers.size())];
  text.replace(start, length, spellings[pick(rng, std::size(spellings))]);
}

// Every number of a resolved configuration is finite: what a stage relies on after success.
bool all_finite(const json& node) {
  if (node.is_number_float()) return std::isfinite(node.get<double>());
  if (node.is_structured())
    for (const json& child : node)
      if (!all_finite(child)) return false;
  return true;
}

enum class Outcome { ok, config_error };

// Returns how the case ended; fails the test on anything but ConfigError.
Outcome run_case(const std::function<json()>& load) {
  try {
    const json resolved = load();
    pl::material_from(resolved);
    EXPECT_TRUE(all_finite(resolved)) << resolved.dump();
    return Outcome::ok;
  } catch (const ConfigError& e) {
    const std::string message = e.what();
    EXPECT_FALSE(message.empty());
    for (unsigned char c : message) {
      EXPECT_TRUE(c >= 0x20 && c < 0x7f) << "unprintable byte in: " << message;
      if (!(c >= 0x20 && c < 0x7f)) break;
    }
    return Outcome::config_error;
  } catch (const std::exception& e) {
    ADD_FAILURE() << "a " << typeid(e).name() << " escaped: " << e.what();
  } catch (...) {
    ADD_FAILURE() << "a non-std exception escaped";
  }
  return Outcome::config_error;
}

TEST(ConfigFuzz, TenThousandMutationsEndInSuccessOrConfigError) {
  const json valid = json::parse(kValidConfig);
  ASSERT_NO_THROW(pl::resolve(valid));
  Rng rng(20240601);
  int successes = 0, errors = 0;
  for (int trial = 0; trial < kTrials; ++trial) {
    json config = valid;
    const std::size_t tree_mutations = pick(rng, 3);
    for (std::size_t m = 0; m < tree_mutations && !config.empty(); ++m) mutate_tree(config, rng);
    std::string text = config.dump(pick(rng, 2) ? 2 : -1);
    if (pick(rng, 2)) mutate_text(text, rng);
    std::vector<std::string> overrides;
    if (pick(rng, 3) == 0) overrides.push_back(random_override(rng));
    const Outcome outcome = run_case([&] {
      json config = pl::parse_json_text(text, "fuzz.json");
      if (config.is_object())
        for (const std::string& assignment : overrides) pl::apply_override(config, assignment);
      return pl::resolve(config, "fuzz.json");
    });
    (outcome == Outcome::ok ? successes : errors)++;
    if (::testing::Test::HasFailure()) {
      ADD_FAILURE() << "trial " << trial << " input (first 300 bytes): " << text.substr(0, 300);
      break;
    }
  }
  std::cout << "config fuzz (in-test configuration): " << kTrials << " cases, " << successes
            << " valid, " << errors << " ConfigError\n";
  RecordProperty("successes", successes);
  RecordProperty("config_errors", errors);
  EXPECT_GT(successes, 100) << "the mutations should leave some configurations valid";
  EXPECT_GT(errors, 1000);
}

// The issue's own case: thousands of mutations of experiments/quick.json, read from a file as a
// stage reads it (load_experiment with --set overrides).
TEST(ConfigFuzz, QuickExperimentFileMutationsEndInSuccessOrConfigError) {
  std::ifstream in(DEM_SOURCE_DIR "/experiments/quick.json", std::ios::binary);
  std::ostringstream original;
  original << in.rdbuf();
  const json valid = pl::parse_json_text(original.str(), "quick.json");
  const std::filesystem::path dir =
      std::filesystem::temp_directory_path() / ("dem_config_fuzz_" + std::to_string(::getpid()));
  std::filesystem::create_directories(dir);
  const std::string path = (dir / "quick.json").string();
  Rng rng(20240613);
  int successes = 0, errors = 0;
  for (int trial = 0; trial < kTrials; ++trial) {
    std::string text = original.str();
    if (pick(rng, 4) == 0) {  // the tree, re-serialised
      json config = valid;
      const std::size_t tree_mutations = 1 + pick(rng, 3);
      for (std::size_t m = 0; m < tree_mutations && !config.empty(); ++m) mutate_tree(config, rng);
      text = config.dump(2);
    }
    switch (pick(rng, 3)) {
      case 0:
        mutate_text(text, rng);
        break;
      case 1:
        mutate_number_token(text, rng);
        break;
      default:
        break;
    }
    std::vector<std::string> overrides;
    if (pick(rng, 3) == 0) overrides.push_back(random_override(rng));
    // Removed first: ext4 flushes a file truncated and rewritten when it is closed.
    std::filesystem::remove(path);
    std::ofstream(path, std::ios::binary) << text;
    const Outcome outcome = run_case([&] { return pl::load_experiment(path, overrides); });
    (outcome == Outcome::ok ? successes : errors)++;
    if (::testing::Test::HasFailure()) {
      ADD_FAILURE() << "trial " << trial << " input (first 300 bytes): " << text.substr(0, 300);
      break;
    }
  }
  std::filesystem::remove_all(dir);
  std::cout << "config fuzz (experiments/quick.json): " << kTrials << " cases, " << successes
            << " valid, " << errors << " ConfigError\n";
  RecordProperty("quick_successes", successes);
  RecordProperty("quick_config_errors", errors);
  EXPECT_GT(successes, 100);
  EXPECT_GT(errors, 1000);
}

// The --set class alone: a valid configuration with one to four overrides, each a real key
// (now and then with a stray suffix) given a value of the right kind at the edges of its
// range, of the wrong kind, or malformed, as a stage's command line would pass them.
std::string edge_value(Rng& rng) {
  static const char* const edges[] = {"0",
                                      "-0.0",
                                      "1e-300",
                                      "1e300",
                                      "-1e300",
                                      "0.9999999999",
                                      "1",
                                      "2",
                                      "-1",
                                      "1e-12",
                                      "12",
                                      "10000",
                                      "4294967296",
                                      "9223372036854775808",
                                      "-9223372036854775809",
                                      "0.5",
                                      "true",
                                      "false",
                                      "null",
                                      "\"pressure\"",
                                      "\"void_ratio\"",
                                      "\"\"",
                                      "[]",
                                      "[0.3,0.3,0.4]",
                                      "[1e-4,2e-4,3e-4]",
                                      "[-1,2,3]",
                                      "{}",
                                      "{\"a\":1}",
                                      "\"1e5\""};
  if (pick(rng, 3) == 0) {
    char number[64];
    std::snprintf(number, sizeof number, "%.17g",
                  std::ldexp(static_cast<double>(pick(rng, 2000)) / 1000.0 - 1.0,
                             static_cast<int>(pick(rng, 40)) - 20));
    return number;
  }
  return edges[pick(rng, std::size(edges))];
}

TEST(OverrideFuzz, TenThousandOverrideSetsEndInSuccessOrConfigError) {
  const json valid = json::parse(kValidConfig);
  const auto& keys = pl::experiment_schema().keys();
  Rng rng(20261224);
  int successes = 0, errors = 0;
  for (int trial = 0; trial < kTrials; ++trial) {
    std::vector<std::string> overrides;
    const std::size_t count = 1 + pick(rng, 4);
    for (std::size_t k = 0; k < count; ++k) {
      if (pick(rng, 4) == 0) {
        overrides.push_back(random_override(rng));
        continue;
      }
      std::string key = keys[pick(rng, keys.size())].key;
      if (pick(rng, 20) == 0) key += random_key(rng);
      overrides.push_back(key + "=" + edge_value(rng));
    }
    const Outcome outcome = run_case([&] {
      json config = valid;
      for (const std::string& assignment : overrides) pl::apply_override(config, assignment);
      return pl::resolve(config, "fuzz.json");
    });
    (outcome == Outcome::ok ? successes : errors)++;
    if (::testing::Test::HasFailure()) {
      std::string all;
      for (const std::string& o : overrides) all += " --set '" + o + "'";
      ADD_FAILURE() << "trial " << trial << ":" << all;
      break;
    }
  }
  std::cout << "override fuzz (--set): " << kTrials << " cases, " << successes << " valid, "
            << errors << " ConfigError\n";
  RecordProperty("override_successes", successes);
  RecordProperty("override_config_errors", errors);
  EXPECT_GT(successes, 500);
  EXPECT_GT(errors, 1000);
}

}  // namespace
