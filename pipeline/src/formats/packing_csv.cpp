#include "dem/pipeline/formats/packing_csv.hpp"

#include <algorithm>
#include <array>
#include <charconv>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <stdexcept>
#include <string_view>
#include <vector>

#include "dem/neighbor_search.hpp"
#include "dem/pipeline/formats/number_text.hpp"

namespace dem::pipeline {

namespace {

constexpr std::string_view kHeaderPrefix = "# Lx Ly Lz =";
constexpr std::size_t kBasicColumns = 4;      // x,y,z,radius
constexpr std::size_t kExtendedColumns = 10;  // ... ,vx,vy,vz,wx,wy,wz
// Round-off of the writer's wrap into [0, L) may leave a coordinate just outside.
constexpr double kWrapTolerance = 1e-12;
// Beyond this, an overlap is no longer a contact but a broken file.
constexpr double kMaxOverlapOfSmallerRadius = 0.5;
// The neighbour search bins the box into cells of the largest diameter: a box far too large for
// its grains (typically a damaged header, "1" for "1e-3") would ask for up to 2^30 of them,
// gigabytes, before anything else. A loose packing needs a few tens of cells per grain.
constexpr double kMinCellLimit = 1 << 20;
constexpr double kCellsPerGrain = 64;

[[noreturn]] void fail(const std::string& path, std::size_t line, const std::string& reason) {
  throw std::runtime_error(path + (line ? ":" + std::to_string(line) : std::string()) + ": " +
                           reason);
}

// A field as quoted in a message: short and printable whatever bytes the file holds.
std::string shown(std::string_view field) {
  constexpr std::size_t max_chars = 40;
  std::string out = "'";
  for (unsigned char c : field.substr(0, max_chars)) {
    if (c >= 0x20 && c < 0x7f) {
      out.push_back(static_cast<char>(c));
    } else {
      char escaped[8];
      std::snprintf(escaped, sizeof escaped, "\\x%02x", c);
      out += escaped;
    }
  }
  return out + (field.size() > max_chars ? "...'" : "'");
}

// from_chars gives the exact round trip of %.17g and, unlike strtod, ignores the locale and
// refuses leading blanks or '+'. NaN and Inf parse here and are refused by the caller.
double parse_field(std::string_view field, const std::string& path, std::size_t line,
                   std::string_view what) {
  double value = 0.0;
  const char* end = field.data() + field.size();
  const auto [ptr, ec] = std::from_chars(field.data(), end, value);
  if (ec == std::errc::result_out_of_range)
    fail(path, line, std::string(what) + " " + shown(field) + " is out of the double range");
  if (ec != std::errc() || ptr != end || field.empty())
    fail(path, line, std::string(what) + " " + shown(field) + " is not a number");
  if (!std::isfinite(value))
    fail(path, line, std::string(what) + " " + shown(field) + " is not finite");
  return value;
}

std::vector<std::string_view> split(std::string_view text, char separator) {
  std::vector<std::string_view> parts;
  std::size_t start = 0;
  while (true) {
    const std::size_t at = text.find(separator, start);
    parts.push_back(text.substr(start, at == text.npos ? text.npos : at - start));
    if (at == text.npos) return parts;
    start = at + 1;
  }
}

Vec3 read_box(std::string_view header, const std::string& path) {
  if (!header.starts_with(kHeaderPrefix))
    fail(path, 1, "expected the header '# Lx Ly Lz = <Lx> <Ly> <Lz>', got " + shown(header));
  std::vector<std::string_view> numbers;
  for (std::string_view token : split(header.substr(kHeaderPrefix.size()), ' '))
    if (!token.empty()) numbers.push_back(token);
  if (numbers.size() != 3)
    fail(path, 1,
         "the header needs three box lengths after '=', got " + std::to_string(numbers.size()));
  Vec3 box;
  static constexpr const char* names[] = {"box length Lx", "box length Ly", "box length Lz"};
  for (int a = 0; a < 3; ++a) {
    box[a] = parse_field(numbers[a], path, 1, names[a]);
    if (!(box[a] > 0.0))
      fail(path, 1, std::string(names[a]) + " = " + format_number(box[a]) + " m must be > 0");
  }
  return box;
}

// Accepts [0, L); pulls values within kWrapTolerance L outside back in.
double wrap_into_box(double value, double length, const std::string& path, std::size_t line,
                     char axis) {
  if (value >= 0.0 && value < length) return value;
  const double tolerance = kWrapTolerance * length;
  if (value < 0.0 && value >= -tolerance) {
    const double wrapped = value + length;
    // value + L can round to L itself; 0 is then the nearest point of the box.
    return wrapped < length ? wrapped : 0.0;
  }
  if (value >= length && value < length + tolerance) return value - length;
  fail(path, line,
       std::string(1, axis) + " = " + format_number(value) + " m is outside the box [0, " +
           format_number(length) + ")");
}

void check_overlaps(const System& system, const std::string& path) {
  const Particles& p = system.particles;
  const double largest = *std::max_element(p.radius.begin(), p.radius.end());
  for (int a = 0; a < 3; ++a)
    if (system.cell.lengths[a] < 2.0 * largest)
      fail(path, 0,
           "box length " + format_number(system.cell.lengths[a]) +
               " m is narrower than the largest grain diameter " + format_number(2.0 * largest) +
               " m, so a grain would touch its own periodic image");
  double cells = 1.0;
  for (int a = 0; a < 3; ++a) cells *= system.cell.lengths[a] / (2.0 * largest);
  const double cell_limit = std::max(kMinCellLimit, kCellsPerGrain * p.size());
  if (!(cells <= cell_limit)) {
    char spans[32];
    std::snprintf(spans, sizeof spans, "%.3g", cells);
    fail(path, 0,
         "the box is far too large for its grains: it spans " + std::string(spans) +
             " cells of the largest grain diameter for " + std::to_string(p.size()) +
             " grains (at most " + std::to_string(static_cast<long long>(cell_limit)) + ")");
  }
  std::vector<PairCandidate> pairs;
  find_pairs(p.x, p.radius, p.kind, system.cell, 0.0, pairs);
  std::size_t offending = 0;
  double worst_ratio = 0.0;
  const PairCandidate* worst = nullptr;
  double worst_overlap = 0.0;
  for (const PairCandidate& pair : pairs) {
    const Vec3 branch = p.x[pair.b] + system.cell.image_shift(pair.image) - p.x[pair.a];
    const double overlap = p.radius[pair.a] + p.radius[pair.b] - branch.norm();
    const double smaller = std::min(p.radius[pair.a], p.radius[pair.b]);
    if (overlap > kMaxOverlapOfSmallerRadius * smaller) {
      ++offending;
      if (overlap / smaller > worst_ratio) {
        worst_ratio = overlap / smaller;
        worst = &pair;
        worst_overlap = overlap;
      }
    }
  }
  if (worst) {
    const auto line_of = [](uint32_t index) { return std::to_string(index + 2); };
    fail(path, 0,
         "the particles on lines " + line_of(worst->a) + " and " + line_of(worst->b) +
             " overlap by " + format_number(worst_overlap) + " m, more than half the smaller " +
             "radius (" + std::to_string(offending) + " such pair" + (offending == 1 ? "" : "s") +
             ")");
  }
}

}  // namespace

System read_packing_csv(const std::string& path, const Material& material) {
  std::error_code ec;
  if (std::filesystem::is_directory(path, ec)) fail(path, 0, "is a directory, not a CSV file");
  std::ifstream in(path, std::ios::binary);
  if (!in) fail(path, 0, std::string("cannot open: ") + std::strerror(errno));
  std::ostringstream buffer;
  buffer << in.rdbuf();
  if (in.bad()) fail(path, 0, "read error");
  const std::string content = buffer.str();
  if (content.empty()) fail(path, 0, "empty file; expected the header '# Lx Ly Lz = ...'");

  std::vector<std::string_view> lines = split(content, '\n');
  if (lines.back().empty()) lines.pop_back();  // the final line's terminator
  for (std::string_view& line : lines)
    if (line.ends_with('\r')) line.remove_suffix(1);  // tolerate files edited on Windows

  System system;
  system.material = material;
  system.cell = Cell{};
  system.cell.lengths = read_box(lines.front(), path);
  system.cell.periodic = {true, true, true};
  system.cell.lees_edwards = false;
  const Vec3& box = system.cell.lengths;

  static constexpr const char* column_names[] = {"x",  "y",  "z",  "radius", "vx",
                                                 "vy", "vz", "wx", "wy",     "wz"};
  for (std::size_t row = 0; row + 1 < lines.size(); ++row) {
    const std::size_t line_number = row + 2;
    const std::string_view line = lines[row + 1];
    if (line.empty()) fail(path, line_number, "blank line (the format has none)");
    const std::vector<std::string_view> fields = split(line, ',');
    if (fields.size() != kBasicColumns && fields.size() != kExtendedColumns)
      fail(path, line_number,
           "expected 4 columns (x,y,z,radius) or 10 (x,y,z,radius,vx,vy,vz,wx,wy,wz), got " +
               std::to_string(fields.size()));
    std::array<double, kExtendedColumns> values{};
    for (std::size_t c = 0; c < fields.size(); ++c)
      values[c] = parse_field(fields[c], path, line_number, column_names[c]);
    const double radius = values[3];
    if (!(radius > 0.0))
      fail(path, line_number, "radius = " + format_number(radius) + " m must be > 0");
    Vec3 position;
    for (int a = 0; a < 3; ++a)
      position[a] = wrap_into_box(values[a], box[a], path, line_number, "xyz"[a]);
    const Vec3 velocity(values[4], values[5], values[6]);
    const Vec3 spin(values[7], values[8], values[9]);
    const std::size_t i =
        system.particles.add(row, Kind::grain, radius, material.density, position, velocity, spin);
    // A radius so small that the mass or the moment of inertia underflows to 0 would give
    // infinite accelerations on the first step.
    const double mass = system.particles.mass[i], inertia = system.particles.inertia[i];
    if (!(mass > 0.0 && std::isfinite(mass) && inertia > 0.0 && std::isfinite(inertia)))
      fail(path, line_number,
           "radius = " + format_number(radius) + " m gives a mass of " + format_number(mass) +
               " kg and a moment of inertia of " + format_number(inertia) +
               " kg m^2, not both positive and finite");
  }
  if (system.particles.size() == 0) fail(path, 0, "no particles after the header");
  check_overlaps(system, path);
  return system;
}

}  // namespace dem::pipeline
