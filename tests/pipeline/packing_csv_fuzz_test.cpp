// Random mutations of a valid packing in the shared format (shared/bench/README.md): every case
// must end in a one-line std::runtime_error "<path>[:line]: reason" or in a System whose every
// value is finite and valid for the engine. Nothing else may escape, nothing may crash.
#include <unistd.h>

#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <map>
#include <random>
#include <sstream>
#include <string>
#include <typeinfo>
#include <vector>

#include "dem/neighbor_search.hpp"
#include "dem/pipeline/formats/packing_csv.hpp"
#include "scenes.hpp"

namespace {

namespace pl = dem::pipeline;
using Rng = std::mt19937_64;

using dem::pipeline::test::pick;

// The header and the first 40 particles of the 4000-grain bench packing: a valid small file,
// byte for byte in the shared format.
std::string small_packing() {
  std::ifstream in(DEM_SHARED_DIR "/bench/packing_N4000.csv", std::ios::binary);
  std::string text, line;
  for (int n = 0; n < 41 && std::getline(in, line); ++n) text += line + "\n";
  return text;
}

std::vector<std::string> split_lines(const std::string& text) {
  std::vector<std::string> lines;
  std::istringstream in(text);
  for (std::string line; std::getline(in, line);) lines.push_back(line);
  return lines;
}

std::string join_lines(const std::vector<std::string>& lines) {
  std::string text;
  for (const std::string& line : lines) text += line + "\n";
  return text;
}

std::vector<std::string> split_fields(const std::string& line) {
  std::vector<std::string> fields;
  size_t start = 0;
  for (size_t comma = line.find(',');; comma = line.find(',', start)) {
    fields.push_back(line.substr(start, comma - start));
    if (comma == std::string::npos) return fields;
    start = comma + 1;
  }
}

std::string join_fields(const std::vector<std::string>& fields) {
  std::string line;
  for (size_t f = 0; f < fields.size(); ++f) line += (f ? "," : "") + fields[f];
  return line;
}

std::string random_bytes(Rng& rng, size_t n) {
  std::string bytes(n, '\0');
  for (char& c : bytes) c = static_cast<char>(pick(rng, 256));
  return bytes;
}

std::string strange_number(Rng& rng) {
  using namespace std::string_literals;
  static const std::string numbers[] = {
      "nan",   "NaN",    "-nan",  "nan(0x1)", "inf",    "-inf",     "Infinity", "-infinity",
      "1e309", "-1e309", "1e308", "-1e308",   "1e300",  "4.9e-324", "1e-320",   "1e-200",
      "1e-60", "1e-70",  "0",     "-0",       "-1e-4",  "-1",       "",         " 1e-4",
      "1e-4 ", "+1e-4",  "1E-4",  "0x1p-4",   ".0001",  "1.e-4",    "1e",       "e5",
      "1e-4x", "1,0",    "\xff",  "\0"s,      "1e-4\r", "0.5",      "2",        "1e5"};
  return numbers[pick(rng, std::size(numbers))];
}

// One mutation of the valid text; `family` says which kind.
std::string mutate(const std::string& valid, const std::string& family, Rng& rng) {
  std::vector<std::string> lines = split_lines(valid);
  const size_t rows = lines.size() - 1;
  const auto random_row = [&] { return 1 + pick(rng, rows); };
  if (family == "byte flips") {
    std::string text = valid;
    const size_t flips = 1 + pick(rng, 8);
    for (size_t f = 0; f < flips; ++f)
      text[pick(rng, text.size())] ^= static_cast<char>(1 + pick(rng, 255));
    return text;
  }
  if (family == "deleted lines") {
    const size_t count = 1 + pick(rng, 3);
    for (size_t d = 0; d < count && !lines.empty(); ++d)
      lines.erase(lines.begin() + pick(rng, lines.size()));
    return join_lines(lines);
  }
  if (family == "duplicated or moved lines") {
    const size_t from = pick(rng, lines.size());
    const size_t to = pick(rng, lines.size() + 1);
    if (pick(rng, 2)) {
      lines.insert(lines.begin() + to, lines[from]);  // duplicated
    } else {
      std::swap(lines[from], lines[pick(rng, lines.size())]);  // moved
    }
    return join_lines(lines);
  }
  if (family == "wrong header") {
    static const char* const headers[] = {
        "",
        "#",
        "# Lx Ly =",
        "# Lx Ly Lz =",
        "# Lx Ly Lz = 0.0027717856363370401 0.0027717856363370401",
        "# Lx Ly Lz = 0.0027717856363370401 0.0027717856363370401 0.0027717856363370401 1",
        "# Lx Ly Lz = 0.0027717856363370401,0.0027717856363370401,0.0027717856363370401",
        "#Lx Ly Lz = 0.0027717856363370401 0.0027717856363370401 0.0027717856363370401",
        "# lx ly lz = 0.0027717856363370401 0.0027717856363370401 0.0027717856363370401",
        "# Lx Ly Lz =  0.0027717856363370401  0.0027717856363370401  0.0027717856363370401 ",
        "# Lx Ly Lz = 0.0027717856363370401\t0.0027717856363370401\t0.0027717856363370401",
        "0.00097165466614927308,0.0015166637377566627,0.002416534519601791,7.4999999999999993e-05",
    };
    const size_t choice = pick(rng, std::size(headers) + 3);
    if (choice < std::size(headers)) {
      lines[0] = headers[choice];
    } else {  // three box lengths, one or all of them strange
      std::string box[3] = {"0.0027717856363370401", "0.0027717856363370401",
                            "0.0027717856363370401"};
      if (choice == std::size(headers)) {
        box[pick(rng, 3)] = strange_number(rng);
      } else if (choice == std::size(headers) + 1) {
        for (std::string& b : box) b = strange_number(rng);
      } else {  // a larger or smaller cube: sparse, or too small for the grains
        static const char* const lengths[] = {"1",    "1000", "1e100", "1e300", "0.03",
                                              "0.01", "3e-4", "2e-4",  "1e-9",  "1e-300"};
        for (std::string& b : box) b = lengths[pick(rng, std::size(lengths))];
      }
      lines[0] = "# Lx Ly Lz = " + box[0] + " " + box[1] + " " + box[2];
    }
    return join_lines(lines);
  }
  if (family == "bad radius" || family == "bad coordinate") {
    const size_t row = random_row();
    std::vector<std::string> fields = split_fields(lines[row]);
    const size_t column = family == "bad radius" ? 3 : pick(rng, 3);
    if (family == "bad coordinate" && pick(rng, 2)) {
      // Just outside (or on the edge of) the box, or far outside.
      static const char* const outside[] = {"0.0027717856363370401",
                                            "0.0027717856363371",
                                            "0.0027717856363400000",
                                            "0.0055",
                                            "-1e-20",
                                            "-1e-15",
                                            "-0.0001",
                                            "1e300",
                                            "-1e300"};
      fields[column] = outside[pick(rng, std::size(outside))];
    } else {
      fields[column] = strange_number(rng);
    }
    lines[row] = join_fields(fields);
    return join_lines(lines);
  }
  if (family == "field count") {
    const size_t row = random_row();
    std::vector<std::string> fields = split_fields(lines[row]);
    switch (pick(rng, 7)) {
      case 0:  // too few
        fields.resize(pick(rng, 4));
        break;
      case 1:  // too many
        fields.resize(5 + pick(rng, 8), "0");
        break;
      case 2:  // ten, with velocities and spins valid or strange
        fields.resize(10, "0");
        for (size_t c = 4; c < 10; ++c)
          if (pick(rng, 3) == 0) fields[c] = pick(rng, 2) ? "1e300" : strange_number(rng);
        break;
      case 3:  // a trailing comma
        fields.push_back("");
        break;
      case 4:  // spaces instead of commas
        lines[row] = fields[0] + " " + fields[1] + " " + fields[2] + " " + fields[3];
        return join_lines(lines);
      case 5:  // a blank line
        lines.insert(lines.begin() + static_cast<std::ptrdiff_t>(row), "");
        return join_lines(lines);
      default:  // semicolons
        lines[row] = fields[0] + ";" + fields[1] + ";" + fields[2] + ";" + fields[3];
        return join_lines(lines);
    }
    lines[row] = join_fields(fields);
    return join_lines(lines);
  }
  if (family == "empty or header only") {
    static const char* const texts[] = {"", "\n", "\r\n", "\n\n", " "};
    const size_t choice = pick(rng, std::size(texts) + 2);
    if (choice < std::size(texts)) return texts[choice];
    return lines[0] + (choice == std::size(texts) ? "\n" : "");
  }
  if (family == "binary garbage") {
    switch (pick(rng, 3)) {
      case 0:
        return random_bytes(rng, pick(rng, 4096));
      case 1: {  // a region overwritten
        std::string text = valid;
        const size_t at = pick(rng, text.size());
        const std::string garbage = random_bytes(rng, 1 + pick(rng, 200));
        text.replace(at, std::min(garbage.size(), text.size() - at), garbage);
        return text;
      }
      default:  // appended
        return valid + random_bytes(rng, 1 + pick(rng, 200));
    }
  }
  if (family == "very long lines") {
    const size_t row = random_row();
    std::vector<std::string> fields = split_fields(lines[row]);
    const size_t length = 10000 + pick(rng, 200000);
    switch (pick(rng, 5)) {
      case 0:  // a huge number of digits: out of the double range
        fields[pick(rng, 4)] = std::string(length, '7');
        break;
      case 1:  // a long but valid spelling of a coordinate: 0.000...0001
        fields[pick(rng, 3)] = "0.00" + std::string(length, '0') + "1";
        break;
      case 2:  // a long valid mantissa of the radius
        fields[3] = "7.4999999999999993" + std::string(length, '0') + "e-05";
        break;
      case 3:  // thousands of fields
        fields.resize(length / 2, "0");
        break;
      default:  // a line of garbage without a newline
        lines[row] = std::string(length, 'x');
        return join_lines(lines);
    }
    lines[row] = join_fields(fields);
    return join_lines(lines);
  }
  // "line ends": CRLF everywhere, a missing final newline, a lone CR
  std::string text = valid;
  switch (pick(rng, 3)) {
    case 0: {
      std::string crlf;
      for (char c : text) crlf += c == '\n' ? std::string("\r\n") : std::string(1, c);
      return crlf;
    }
    case 1:
      text.pop_back();
      return text;
    default:
      text[text.find('\n')] = '\r';
      return text;
  }
}

// The checks a successful read must pass: the engine could run this System.
void expect_valid(const dem::System& s, const std::string& family, int trial) {
  const auto& p = s.particles;
  const auto where = [&] { return family + " trial " + std::to_string(trial); };
  ASSERT_GT(p.size(), 0u) << where();
  for (int a = 0; a < 3; ++a) {
    EXPECT_TRUE(std::isfinite(s.cell.lengths[a]) && s.cell.lengths[a] > 0) << where();
    EXPECT_TRUE(s.cell.periodic[a]) << where();
  }
  double largest = 0;
  for (size_t i = 0; i < p.size(); ++i) {
    EXPECT_EQ(p.id[i], i) << where();
    EXPECT_EQ(p.kind[i], dem::Kind::grain) << where();
    for (double value : {p.radius[i], p.mass[i], p.inertia[i]})
      EXPECT_TRUE(std::isfinite(value) && value > 0) << where() << " row " << i;
    for (int a = 0; a < 3; ++a) {
      EXPECT_GE(p.x[i][a], 0.0) << where();
      EXPECT_LT(p.x[i][a], s.cell.lengths[a]) << where();
      EXPECT_TRUE(std::isfinite(p.v[i][a]) && std::isfinite(p.w[i][a])) << where();
    }
    largest = std::max(largest, p.radius[i]);
  }
  for (int a = 0; a < 3; ++a) EXPECT_GE(s.cell.lengths[a], 2 * largest) << where();
  std::vector<dem::PairCandidate> pairs;
  dem::find_pairs_brute_force(p.x, p.radius, p.kind, s.cell, 0.0, pairs);
  for (const dem::PairCandidate& pair : pairs) {
    const double gap = (p.x[pair.b] + s.cell.image_shift(pair.image) - p.x[pair.a]).norm() -
                       p.radius[pair.a] - p.radius[pair.b];
    EXPECT_LE(-gap, 0.5 * std::min(p.radius[pair.a], p.radius[pair.b])) << where();
  }
}

TEST(PackingCsvFuzz, MutationsEndInACleanErrorOrAValidPacking) {
  const std::filesystem::path dir =
      std::filesystem::temp_directory_path() / ("dem_packing_fuzz_" + std::to_string(::getpid()));
  std::filesystem::create_directories(dir);
  const std::string path = (dir / "packing.csv").string();
  const std::string valid = small_packing();
  ASSERT_EQ(split_lines(valid).size(), 41u);
  {
    std::ofstream(path, std::ios::binary) << valid;
    ASSERT_EQ(pl::read_packing_csv(path, dem::Material{}).particles.size(), 40u);
  }

  // 11,600 cases: 10^4 per input class, the practice of the most trusted codes.
  const std::vector<std::pair<std::string, int>> families = {{"byte flips", 3200},
                                                             {"deleted lines", 800},
                                                             {"duplicated or moved lines", 800},
                                                             {"wrong header", 1200},
                                                             {"bad radius", 1200},
                                                             {"bad coordinate", 1200},
                                                             {"field count", 1200},
                                                             {"empty or header only", 200},
                                                             {"binary garbage", 1200},
                                                             {"very long lines", 400},
                                                             {"line ends", 200}};
  Rng rng(20240612);
  std::map<std::string, std::pair<int, int>> outcomes;  // family: (accepted, refused)
  std::map<std::string, std::string> example;
  int total = 0;
  // The two checks these mutations made the reader grow: a box of gigabytes of neighbour
  // cells, a grain whose mass or inertia underflows to 0.
  int oversized_boxes = 0, vanishing_masses = 0;
  for (const auto& [family, cases] : families) {
    for (int trial = 0; trial < cases; ++trial, ++total) {
      const std::string text = mutate(valid, family, rng);
      // Removed, not truncated: ext4 flushes a file truncated and rewritten on close (2 ms).
      std::filesystem::remove(path);
      std::ofstream(path, std::ios::binary) << text;
      try {
        const dem::System s = pl::read_packing_csv(path, dem::Material{});
        expect_valid(s, family, trial);
        ++outcomes[family].first;
      } catch (const std::runtime_error& e) {
        const std::string message = e.what();
        EXPECT_EQ(message.rfind(path + ":", 0), 0u) << family << " " << trial << ": " << message;
        EXPECT_GT(message.size(), path.size() + 2) << family << " " << trial;
        EXPECT_EQ(message.find('\n'), std::string::npos)
            << family << " " << trial << ": " << message;
        EXPECT_LT(message.size(), 400u) << family << " " << trial << ": " << message.substr(0, 400);
        ++outcomes[family].second;
        if (message.find("far too large for its grains") != std::string::npos) ++oversized_boxes;
        if (message.find("not both positive and finite") != std::string::npos) ++vanishing_masses;
        if (example[family].empty()) example[family] = message;
      } catch (const std::exception& e) {
        ADD_FAILURE() << family << " " << trial << ": a " << typeid(e).name()
                      << " escaped: " << e.what();
      }
      if (::testing::Test::HasFailure()) {
        ADD_FAILURE() << "input (first 300 bytes): " << text.substr(0, 300);
        std::filesystem::remove_all(dir);
        return;
      }
    }
  }
  std::filesystem::remove_all(dir);

  std::cout << "packing CSV fuzz: " << total << " cases\n";
  int accepted = 0;
  for (const auto& [family, counts] : outcomes) {
    std::cout << "  " << family << ": " << counts.first << " read (valid), " << counts.second
              << " refused" << (example[family].empty() ? "" : ", e.g. " + example[family]) << "\n";
    accepted += counts.first;
  }
  std::cout << "  of the refusals: " << oversized_boxes << " boxes far too large for their grains, "
            << vanishing_masses << " grains with a mass or inertia of 0\n";
  RecordProperty("cases", total);
  RecordProperty("read_valid", accepted);
  RecordProperty("refused", total - accepted);
  EXPECT_GE(total, 10000);
  EXPECT_GT(oversized_boxes, 0);
  EXPECT_GT(vanishing_masses, 0);
  EXPECT_GT(accepted, 0) << "some mutations (CRLF, a moved line) leave the packing valid";
}

}  // namespace
