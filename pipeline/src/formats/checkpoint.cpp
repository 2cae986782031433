#include "dem/pipeline/formats/checkpoint.hpp"

#include "dem/pipeline/runtime/clock.hpp"

#include <bit>
#include <ctime>
#include <exception>
#include <new>
#include <stdexcept>

#include "dem/pipeline/formats/atomic_file.hpp"
#include "dem/pipeline/formats/hdf5_file.hpp"
#include "dem/pipeline/formats/sha256.hpp"
#include "dem/pipeline/formats/state_hash.hpp"
#include "dem/pipeline/runtime/build_info.hpp"

namespace dem::pipeline {

namespace {

using hdf5::File;

constexpr uint8_t flag_active = 1u << 0;
constexpr uint8_t flag_slip = 1u << 1;
constexpr uint8_t flag_rolling_slip = 1u << 2;

std::string dump_json(const nlohmann::json& value, const std::string& what) {
  try {
    return value.dump();
  } catch (const std::exception& e) {
    throw std::invalid_argument(what + " cannot be written as JSON: " + e.what());
  }
}

nlohmann::json parse_json(const std::string& text, const std::string& label,
                          const std::string& object) {
  try {
    return nlohmann::json::parse(text);
  } catch (const std::exception& e) {
    throw std::runtime_error(label + ": " + object + ": not valid JSON: " + e.what());
  }
}

// SHA-256 over everything a checkpoint carries besides the state: the state hash does not cover
// it, and HDF5 checksums only metadata, not the raw data of the text and series datasets, so a
// flipped byte in a series value or in a provenance event would otherwise load silently. Fed
// the texts exactly as stored (not re-serialised JSON) and the series values row by row, in a
// byte order fixed here; every text and list starts with its length.
class ExtrasDigest {
 public:
  ExtrasDigest() { text("dem.checkpoint_extras.v1"); }
  void text(std::string_view value) {
    u64(value.size());
    hash_.update(value);
  }
  void u64(uint64_t value) {
    unsigned char bytes[8];
    for (int b = 0; b < 8; ++b) bytes[b] = static_cast<unsigned char>(value >> (8 * b));
    hash_.update(bytes, sizeof bytes);
  }
  void f64(double value) { u64(std::bit_cast<uint64_t>(value)); }
  std::string hex_digest() const { return hash_.hex_digest(); }

 private:
  Sha256 hash_;
};

// The fields in the order both the writer and the reader feed them; the series values follow
// through f64(), row-major.
void digest_head(ExtrasDigest& d, const std::string& experiment, const std::string& kind,
                 const std::string& controller_text, const std::vector<std::string>& event_texts,
                 const std::string& model_text, uint64_t rebuild_count, size_t series_count) {
  d.text(experiment);
  d.text(kind);
  d.text(controller_text);
  d.u64(event_texts.size());
  for (const std::string& event : event_texts) d.text(event);
  d.text(model_text);
  d.u64(rebuild_count);
  d.u64(series_count);
}

void digest_series_head(ExtrasDigest& d, const std::string& name, const std::string& columns,
                        size_t rows, size_t cols) {
  d.text(name);
  d.text(columns);
  d.u64(rows);
  d.u64(cols);
}

// --- Writing -------------------------------------------------------------------------------------

// Refuses a System whose arrays disagree in length: it would be read out of bounds, and the
// file could never be restored.
void check_storable(const System& system) {
  const Particles& p = system.particles;
  const size_t n = p.size();
  const auto require = [n](size_t size, const char* array) {
    if (size != n)
      throw std::invalid_argument("cannot checkpoint: particles." + std::string(array) + " has " +
                                  std::to_string(size) + " entries for " + std::to_string(n) +
                                  " particles");
  };
  require(p.kind.size(), "kind");
  require(p.radius.size(), "radius");
  require(p.mass.size(), "mass");
  require(p.inertia.size(), "inertia");
  require(p.x.size(), "x");
  require(p.v.size(), "v");
  require(p.w.size(), "w");
  require(p.wraps.size(), "wraps");
  if (system.reference_positions.size() != n)
    throw std::invalid_argument("cannot checkpoint: the neighbour reference has " +
                                std::to_string(system.reference_positions.size()) +
                                " positions for " + std::to_string(n) +
                                " particles (was System::initialize() called?)");
  for (size_t w = 0; w < system.walls.list.size(); ++w)
    for (uint32_t pebble : system.walls.list[w].pebbles)
      if (pebble >= n)
        throw std::invalid_argument("cannot checkpoint: wall " + std::to_string(w) +
                                    " lists pebble index " + std::to_string(pebble) + " of " +
                                    std::to_string(n) + " particles");
}

void check_series(const CheckpointExtras::Series& s) {
  const std::string who = "series '" + s.name + "'";
  if (s.name.empty() || s.name.find('/') != std::string::npos ||
      s.name.find('\0') != std::string::npos)
    throw std::invalid_argument(who + ": a series name must be non-empty and contain no '/'");
  for (const std::string& column : s.columns)
    if (column.empty() || column.find(',') != std::string::npos)
      throw std::invalid_argument(who + ": column name '" + column +
                                  "' must be non-empty and contain no ','");
  for (size_t r = 0; r < s.rows.size(); ++r)
    if (s.rows[r].size() != s.columns.size())
      throw std::invalid_argument(who + ": row " + std::to_string(r) + " has " +
                                  std::to_string(s.rows[r].size()) + " values for " +
                                  std::to_string(s.columns.size()) + " columns");
}

std::string join_columns(const std::vector<std::string>& columns) {
  std::string joined;
  for (size_t c = 0; c < columns.size(); ++c) {
    if (c > 0) joined += ',';
    joined += columns[c];
  }
  return joined;
}

template <class Get>
auto gather(size_t count, const Get& get) {
  std::vector<std::decay_t<decltype(get(size_t{0}))>> out(count);
  for (size_t i = 0; i < count; ++i) out[i] = get(i);
  return out;
}

void write_cell(File& f, const std::string& group, const Cell& cell) {
  f.write_vector(group + "/lengths", std::vector<double>(cell.lengths.begin(), cell.lengths.end()));
  f.write_vector(group + "/periodic",
                 std::vector<uint8_t>(cell.periodic.begin(), cell.periodic.end()));
  f.write_vector(group + "/strain_rate",
                 std::vector<double>(cell.strain_rate.begin(), cell.strain_rate.end()));
  f.set_int64_attribute(group, "lees_edwards", cell.lees_edwards ? 1 : 0);
  f.set_double_attribute(group, "shear_offset", cell.shear_offset);
  f.set_double_attribute(group, "shear_rate", cell.shear_rate);
}

void write_contents(File& f, const System& system, const std::vector<StoredContact>& contacts,
                    const std::string& hash, const std::string& extras_hash,
                    const CheckpointExtras& extras, const std::vector<std::string>& event_texts,
                    const std::string& controller_text, const std::string& model_text) {
  f.create_group("/meta");
  f.set_int64_attribute("/meta", "format_version", checkpoint_format_version);
  f.set_string_attribute("/meta", "engine_version", engine_version());
  f.set_string_attribute("/meta", "created_utc", utc_now());
  f.set_string_attribute("/meta", "state_hash", hash);
  f.set_string_attribute("/meta", "extras_hash", extras_hash);
  f.set_string_attribute("/meta", "experiment", extras.experiment);
  f.set_string_attribute("/meta", "kind", extras.kind);

  const Particles& p = system.particles;
  f.write_vector("/particles/id", p.id);
  std::vector<uint8_t> kind(p.size());
  for (size_t i = 0; i < p.size(); ++i) kind[i] = static_cast<uint8_t>(p.kind[i]);
  f.write_vector("/particles/kind", kind);
  f.write_vector("/particles/radius", p.radius);
  f.write_vector("/particles/mass", p.mass);
  f.write_vector("/particles/inertia", p.inertia);
  f.write_vec3s("/particles/position", p.x);
  f.write_vec3s("/particles/velocity", p.v);
  f.write_vec3s("/particles/angular_velocity", p.w);
  f.write_images("/particles/wraps", p.wraps);
  f.write_vec3s("/particles/reference_position", system.reference_positions);

  const size_t m = contacts.size();
  std::vector<uint64_t> id_i(m), id_j(m);
  std::vector<Image> image(m);
  std::vector<uint8_t> flags(m);
  for (size_t c = 0; c < m; ++c) {
    const StoredContact& s = contacts[c];
    id_i[c] = s.key.id1;
    id_j[c] = s.key.id2;
    image[c] = s.key.image;
    flags[c] = static_cast<uint8_t>((s.history.active ? flag_active : 0) |
                                    (s.history.slip ? flag_slip : 0) |
                                    (s.history.rolling_slip ? flag_rolling_slip : 0));
  }
  f.create_group("/contacts");
  f.write_vector("/contacts/id_i", id_i);
  f.write_vector("/contacts/id_j", id_j);
  f.write_images("/contacts/image", image);
  f.write_vec3s("/contacts/shear_force",
                gather(m, [&](size_t c) { return contacts[c].history.shear_force; }));
  f.write_vec3s("/contacts/rolling_moment",
                gather(m, [&](size_t c) { return contacts[c].history.rolling_moment; }));
  f.write_vec3s("/contacts/normal",
                gather(m, [&](size_t c) { return contacts[c].history.normal; }));
  f.write_vector("/contacts/own_momentum",
                 gather(m, [&](size_t c) { return contacts[c].history.own_momentum; }));
  f.write_vector("/contacts/flags", flags);

  write_cell(f, "/cell", system.cell);
  write_cell(f, "/cell/reference", system.reference_cell);
  f.set_uint64_attribute("/cell", "step", system.step);
  f.set_double_attribute("/cell", "time", system.time);
  f.write_string("/cell/controller", controller_text);

  f.create_group("/walls");
  f.set_int64_attribute("/walls", "count", static_cast<int64_t>(system.walls.list.size()));
  for (size_t w = 0; w < system.walls.list.size(); ++w) {
    const Wall& wall = system.walls.list[w];
    const std::string group = "/walls/" + std::to_string(w);
    f.write_vector(group + "/pebbles", wall.pebbles);
    f.write_vector(group + "/velocity",
                   std::vector<double>(wall.velocity.begin(), wall.velocity.end()));
    f.write_vector(group + "/displacement",
                   std::vector<double>(wall.displacement.begin(), wall.displacement.end()));
    f.set_double_attribute(group, "z", wall.z);
    f.set_double_attribute(group, "pebble_radius", wall.pebble_radius);
  }

  f.create_group("/numerics");
  f.set_double_attribute("/numerics", "dt", system.numerics.dt);
  f.set_double_attribute("/numerics", "skin", system.numerics.skin);
  f.set_double_attribute("/numerics", "mass_scale", system.numerics.mass_scale);
  // A diagnostic counter, not state (the hash leaves it out), kept so that counts continue.
  f.set_uint64_attribute("/numerics", "rebuild_count", system.rebuild_count);

  f.create_group("/energy");
  f.set_double_attribute("/energy", "boundary_work", system.energy.boundary_work);
  f.set_double_attribute("/energy", "slip_heat", system.energy.slip);
  f.set_double_attribute("/energy", "rolling_heat", system.energy.rolling_slip);
  f.set_double_attribute("/energy", "damping_heat", system.energy.damping);

  const Material& mat = system.material;
  f.create_group("/material");
  f.set_double_attribute("/material", "density", mat.density);
  f.set_double_attribute("/material", "kn", mat.kn);
  f.set_double_attribute("/material", "ks", mat.ks);
  f.set_double_attribute("/material", "mu", mat.mu);
  f.set_double_attribute("/material", "mu_r", mat.mu_r);
  f.set_double_attribute("/material", "beta_n", mat.beta_n);
  f.set_double_attribute("/material", "beta_s", mat.beta_s);
  f.set_int64_attribute("/material", "dashpot_mode", static_cast<int64_t>(mat.dashpot_mode));

  f.create_group("/series");
  f.set_int64_attribute("/series", "count", static_cast<int64_t>(extras.series.size()));
  for (size_t k = 0; k < extras.series.size(); ++k) {
    const CheckpointExtras::Series& s = extras.series[k];
    hdf5::DoubleMatrix table{s.rows.size(), s.columns.size(), {}};
    table.values.reserve(table.rows * table.cols);
    for (const std::vector<double>& row : s.rows)
      table.values.insert(table.values.end(), row.begin(), row.end());
    const std::string path = "/series/" + std::to_string(k) + "_" + s.name;
    f.write_matrix(path, table);
    f.set_string_attribute(path, "name", s.name);
    f.set_string_attribute(path, "columns", join_columns(s.columns));
  }

  f.write_strings("/provenance", event_texts);
  f.write_string("/model", model_text);
}

// --- Reading -------------------------------------------------------------------------------------

[[noreturn]] void raise(const File& f, const std::string& object, const std::string& problem) {
  throw std::runtime_error(f.label() + ": " + object + ": " + problem);
}

bool read_flag(const File& f, const std::string& object, const std::string& name) {
  const int64_t value = f.int64_attribute(object, name);
  if (value != 0 && value != 1)
    raise(f, "attribute " + name + " of " + object,
          "is " + std::to_string(value) + ", expected 0 or 1");
  return value == 1;
}

Vec3 read_vec3(const File& f, const std::string& path) {
  const std::vector<double> v = f.read_vector<double>(path, 3);
  return {v[0], v[1], v[2]};
}

Cell read_cell(const File& f, const std::string& group) {
  Cell cell;
  cell.lengths = read_vec3(f, group + "/lengths");
  const std::vector<uint8_t> periodic = f.read_vector<uint8_t>(group + "/periodic", 3);
  for (int a = 0; a < 3; ++a) {
    if (periodic[a] > 1)
      raise(f, "dataset " + group + "/periodic",
            "holds " + std::to_string(periodic[a]) + ", expected 0 or 1");
    cell.periodic[a] = periodic[a] == 1;
  }
  cell.strain_rate = read_vec3(f, group + "/strain_rate");
  cell.lees_edwards = read_flag(f, group, "lees_edwards");
  cell.shear_offset = f.double_attribute(group, "shear_offset");
  cell.shear_rate = f.double_attribute(group, "shear_rate");
  return cell;
}

void read_particles(const File& f, System& system) {
  Particles& p = system.particles;
  p.id = f.read_vector<uint64_t>("/particles/id");
  const size_t n = p.id.size();
  const std::vector<uint8_t> kind = f.read_vector<uint8_t>("/particles/kind", n);
  p.kind.resize(n);
  for (size_t i = 0; i < n; ++i) {
    if (kind[i] != static_cast<uint8_t>(Kind::grain) && kind[i] != static_cast<uint8_t>(Kind::wall))
      raise(f, "dataset /particles/kind",
            "row " + std::to_string(i) + " holds " + std::to_string(kind[i]) +
                ", neither grain (0) nor wall (1)");
    p.kind[i] = static_cast<Kind>(kind[i]);
  }
  p.radius = f.read_vector<double>("/particles/radius", n);
  p.mass = f.read_vector<double>("/particles/mass", n);
  p.inertia = f.read_vector<double>("/particles/inertia", n);
  p.x = f.read_vec3s("/particles/position", n);
  p.v = f.read_vec3s("/particles/velocity", n);
  p.w = f.read_vec3s("/particles/angular_velocity", n);
  p.wraps = f.read_images("/particles/wraps", n);
  // Derived arrays: System::restore() fills inverse masses, compute_forces() the rest.
  p.inv_mass.assign(n, 0.0);
  p.inv_inertia.assign(n, 0.0);
  p.force.assign(n, Vec3::Zero());
  p.torque.assign(n, Vec3::Zero());
  system.reference_positions = f.read_vec3s("/particles/reference_position", n);
}

std::vector<StoredContact> read_contacts(const File& f) {
  const std::vector<uint64_t> id_i = f.read_vector<uint64_t>("/contacts/id_i");
  const size_t m = id_i.size();
  const std::vector<uint64_t> id_j = f.read_vector<uint64_t>("/contacts/id_j", m);
  const std::vector<Image> image = f.read_images("/contacts/image", m);
  const std::vector<Vec3> shear = f.read_vec3s("/contacts/shear_force", m);
  const std::vector<Vec3> rolling = f.read_vec3s("/contacts/rolling_moment", m);
  const std::vector<Vec3> normal = f.read_vec3s("/contacts/normal", m);
  const std::vector<double> own_momentum = f.read_vector<double>("/contacts/own_momentum", m);
  const std::vector<uint8_t> flags = f.read_vector<uint8_t>("/contacts/flags", m);
  std::vector<StoredContact> contacts(m);
  for (size_t c = 0; c < m; ++c) {
    if (flags[c] & ~(flag_active | flag_slip | flag_rolling_slip))
      raise(f, "dataset /contacts/flags",
            "row " + std::to_string(c) + " holds " + std::to_string(flags[c]) +
                ", which sets bits other than active (1), slip (2) and rolling_slip (4)");
    contacts[c].key = {id_i[c], id_j[c], image[c]};
    contacts[c].history.shear_force = shear[c];
    contacts[c].history.rolling_moment = rolling[c];
    contacts[c].history.normal = normal[c];
    contacts[c].history.own_momentum = own_momentum[c];
    contacts[c].history.active = flags[c] & flag_active;
    contacts[c].history.slip = flags[c] & flag_slip;
    contacts[c].history.rolling_slip = flags[c] & flag_rolling_slip;
  }
  return contacts;
}

// Reads an int64 count attribute that must be non-negative and not absurd for its group.
size_t read_count(const File& f, const std::string& group) {
  const int64_t count = f.int64_attribute(group, "count");
  const size_t present = f.children(group).size();
  if (count < 0 || static_cast<size_t>(count) != present)
    raise(f, "attribute count of " + group,
          "is " + std::to_string(count) + " but the group holds " + std::to_string(present) +
              " entries");
  return static_cast<size_t>(count);
}

void read_walls(const File& f, System& system) {
  const size_t count = read_count(f, "/walls");
  const size_t n = system.particles.size();
  system.walls.list.assign(count, Wall{});
  for (size_t w = 0; w < count; ++w) {
    Wall& wall = system.walls.list[w];
    const std::string group = "/walls/" + std::to_string(w);
    wall.pebbles = f.read_vector<uint32_t>(group + "/pebbles");
    for (uint32_t pebble : wall.pebbles)
      if (pebble >= n)
        raise(f, "dataset " + group + "/pebbles",
              "pebble index " + std::to_string(pebble) + " is beyond the " + std::to_string(n) +
                  " particles");
    wall.velocity = read_vec3(f, group + "/velocity");
    wall.displacement = read_vec3(f, group + "/displacement");
    wall.z = f.double_attribute(group, "z");
    wall.pebble_radius = f.double_attribute(group, "pebble_radius");
  }
}

void read_numerics_and_material(const File& f, System& system) {
  system.numerics.dt = f.double_attribute("/numerics", "dt");
  system.numerics.skin = f.double_attribute("/numerics", "skin");
  system.numerics.mass_scale = f.double_attribute("/numerics", "mass_scale");
  system.rebuild_count = f.uint64_attribute("/numerics", "rebuild_count");
  system.energy.boundary_work = f.double_attribute("/energy", "boundary_work");
  system.energy.slip = f.double_attribute("/energy", "slip_heat");
  system.energy.rolling_slip = f.double_attribute("/energy", "rolling_heat");
  system.energy.damping = f.double_attribute("/energy", "damping_heat");

  Material& mat = system.material;
  mat.density = f.double_attribute("/material", "density");
  mat.kn = f.double_attribute("/material", "kn");
  mat.ks = f.double_attribute("/material", "ks");
  mat.mu = f.double_attribute("/material", "mu");
  mat.mu_r = f.double_attribute("/material", "mu_r");
  mat.beta_n = f.double_attribute("/material", "beta_n");
  mat.beta_s = f.double_attribute("/material", "beta_s");
  const int64_t mode = f.int64_attribute("/material", "dashpot_mode");
  if (!is_dashpot_mode(mode))
    raise(f, "attribute dashpot_mode of /material",
          "is " + std::to_string(mode) + ", expected 0, 1, 2 or 3");
  mat.dashpot_mode = static_cast<DashpotMode>(mode);
}

std::vector<std::string> split_columns(const std::string& joined) {
  std::vector<std::string> columns;
  if (joined.empty()) return columns;
  size_t start = 0;
  for (size_t comma = joined.find(',');; comma = joined.find(',', start)) {
    columns.push_back(joined.substr(start, comma - start));
    if (comma == std::string::npos) break;
    start = comma + 1;
  }
  return columns;
}

// Reads the series and feeds them to `digest` in index order, as the writer did.
std::vector<CheckpointExtras::Series> read_series(const File& f, ExtrasDigest& digest) {
  const size_t count = read_count(f, "/series");
  std::vector<CheckpointExtras::Series> series(count);
  std::vector<std::string> column_texts(count);
  std::vector<bool> seen(count, false);
  for (const std::string& link : f.children("/series")) {
    // "<k>_<name>": k orders the series (names sort "10_" before "2_", so parse it).
    const std::string path = "/series/" + link;
    const size_t underscore = link.find('_');
    size_t k = count;  // "not a valid index" until parsed
    if (underscore != std::string::npos && underscore > 0 && underscore <= 9 &&
        link.find_first_not_of("0123456789") == underscore)
      k = std::stoul(link.substr(0, underscore));
    if (k >= count || seen[k])
      raise(f, "dataset " + path,
            "name is not <index>_<name> with a distinct index below " + std::to_string(count));
    seen[k] = true;
    CheckpointExtras::Series& s = series[k];
    s.name = f.string_attribute(path, "name");
    column_texts[k] = f.string_attribute(path, "columns");
    s.columns = split_columns(column_texts[k]);
    const hdf5::DoubleMatrix table = f.read_matrix(path);
    if (table.cols != s.columns.size())
      raise(f, "dataset " + path,
            "has " + std::to_string(table.cols) + " columns but names " +
                std::to_string(s.columns.size()));
    s.rows.resize(table.rows);
    for (size_t r = 0; r < table.rows; ++r)
      s.rows[r].assign(table.values.begin() + static_cast<std::ptrdiff_t>(r * table.cols),
                       table.values.begin() + static_cast<std::ptrdiff_t>((r + 1) * table.cols));
  }
  for (size_t k = 0; k < count; ++k) {
    const CheckpointExtras::Series& s = series[k];
    digest_series_head(digest, s.name, column_texts[k], s.rows.size(), s.columns.size());
    for (const std::vector<double>& row : s.rows)
      for (double value : row) digest.f64(value);
  }
  return series;
}

LoadedCheckpoint read_and_verify(const std::string& path) {
  const File f = File::open_read_only(path);
  const int64_t version = f.int64_attribute("/meta", "format_version");
  if (version != checkpoint_format_version)
    throw std::runtime_error(path + ": checkpoint format version " + std::to_string(version) +
                             ", this build reads version " +
                             std::to_string(checkpoint_format_version));
  const std::string stored_hash = f.string_attribute("/meta", "state_hash");

  LoadedCheckpoint loaded;
  CheckpointExtras& extras = loaded.extras;
  extras.experiment = f.string_attribute("/meta", "experiment");
  extras.kind = f.string_attribute("/meta", "kind");

  System& system = loaded.system;
  read_particles(f, system);
  const std::vector<StoredContact> contacts = read_contacts(f);
  system.cell = read_cell(f, "/cell");
  system.reference_cell = read_cell(f, "/cell/reference");
  system.step = f.uint64_attribute("/cell", "step");
  system.time = f.double_attribute("/cell", "time");
  read_walls(f, system);
  read_numerics_and_material(f, system);

  // Files written before the extras hash existed have none; damage cannot remove it (the
  // attributes live in checksummed object headers), only deliberate editing can.
  const bool has_extras_hash = f.has_attribute("/meta", "extras_hash");
  const std::string stored_extras_hash =
      has_extras_hash ? f.string_attribute("/meta", "extras_hash") : std::string();
  const std::string controller_text = f.read_string("/cell/controller");
  const std::vector<std::string> event_texts = f.read_strings("/provenance");
  const std::string model_text = f.read_string("/model");
  const size_t series_count = read_count(f, "/series");
  ExtrasDigest digest;
  digest_head(digest, extras.experiment, extras.kind, controller_text, event_texts, model_text,
              system.rebuild_count, series_count);
  extras.series = read_series(f, digest);
  // Checked before the texts are parsed: damage is reported as damage, not as bad JSON.
  if (has_extras_hash) {
    const std::string content_extras_hash = digest.hex_digest();
    if (content_extras_hash != stored_extras_hash)
      throw std::runtime_error(path + ": stored extras hash " + stored_extras_hash +
                               " does not match its series, provenance, controller and model " +
                               "(which hash to " + content_extras_hash +
                               "): the file was altered or damaged after it was written");
  }
  extras.controller = parse_json(controller_text, path, "dataset /cell/controller");
  for (size_t e = 0; e < event_texts.size(); ++e)
    extras.events.push_back(
        parse_json(event_texts[e], path, "dataset /provenance, event " + std::to_string(e)));
  extras.model = parse_json(model_text, path, "dataset /model");

  // The content first: a file altered after writing is reported as such, not as whatever
  // inconsistency the alteration would cause on restoring.
  const std::string content_hash = state_hash(system, contacts);
  if (content_hash != stored_hash)
    throw std::runtime_error(path + ": stored state hash " + stored_hash +
                             " does not match its content (which hashes to " + content_hash +
                             "): the file was altered or damaged after it was written");
  try {
    system.restore(contacts);
  } catch (const std::exception& e) {
    throw std::runtime_error(path + ": cannot restore the stored state: " + e.what());
  }
  loaded.state_hash = state_hash(system);
  if (loaded.state_hash != stored_hash)
    throw std::runtime_error(path + ": the restored state hashes to " + loaded.state_hash +
                             ", not to the stored " + stored_hash +
                             " (System::restore did not reproduce the stored contacts)");
  return loaded;
}

}  // namespace

void write_checkpoint(const std::string& path, const System& system,
                      const CheckpointExtras& extras) {
  // Everything that can be refused is checked before the file is touched.
  check_storable(system);
  for (const CheckpointExtras::Series& s : extras.series) check_series(s);
  const std::string controller_text = dump_json(extras.controller, "the controller state");
  const std::string model_text = dump_json(extras.model, "the model description");
  std::vector<std::string> event_texts;
  event_texts.reserve(extras.events.size());
  for (size_t e = 0; e < extras.events.size(); ++e)
    event_texts.push_back(dump_json(extras.events[e], "provenance event " + std::to_string(e)));

  const std::vector<StoredContact> contacts = system.stored_contacts();
  const std::string hash = state_hash(system, contacts);
  ExtrasDigest digest;
  digest_head(digest, extras.experiment, extras.kind, controller_text, event_texts, model_text,
              system.rebuild_count, extras.series.size());
  for (const CheckpointExtras::Series& s : extras.series) {
    digest_series_head(digest, s.name, join_columns(s.columns), s.rows.size(), s.columns.size());
    for (const std::vector<double>& row : s.rows)
      for (double value : row) digest.f64(value);
  }
  const std::string extras_hash = digest.hex_digest();
  write_atomically(path, [&](const std::string& temporary) {
    File f = File::create(temporary, path);
    write_contents(f, system, contacts, hash, extras_hash, extras, event_texts, controller_text,
                   model_text);
    f.close();
  });
}

LoadedCheckpoint read_checkpoint(const std::string& path) {
  try {
    return read_and_verify(path);
  } catch (const std::bad_alloc&) {
    // Sizes come from the file: a damaged one may ask for more memory than there is.
    throw std::runtime_error(path + ": a dataset is too large to read (is the file damaged?)");
  } catch (const std::length_error&) {
    throw std::runtime_error(path + ": a dataset is too large to read (is the file damaged?)");
  }
}

}  // namespace dem::pipeline
