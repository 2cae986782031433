// Damaged checkpoints, tried systematically: random byte flips, truncations and wrong datasets
// (deleted, renamed, resized, retyped, reshaped; attributes likewise). Every case must end in a
// clean, one-line error naming the file, or in a load whose state is the original one (damage
// in unused bytes). Never a crash, never HDF5's own error stack on stderr, never a silently
// different start.
#include <fcntl.h>
#include <hdf5.h>
#include <sys/resource.h>
#include <unistd.h>

#include <gtest/gtest.h>

#include <cctype>
#include <cmath>
#include <csignal>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <functional>
#include <iostream>
#include <limits>
#include <map>
#include <random>
#include <string>
#include <utility>
#include <vector>

#include "dem/pipeline/formats/atomic_file.hpp"
#include "dem/pipeline/formats/checkpoint.hpp"
#include "dem/pipeline/formats/hdf5_file.hpp"
#include "dem/pipeline/formats/state_hash.hpp"
#include "scenes.hpp"

// HDF5 1.10 leaks a little on some error paths while reading damaged metadata; that is the
// library's, not ours (see checkpoint_test.cpp, which defines the LeakSanitizer suppression
// for the whole test executable).

namespace dem::pipeline {
namespace {

using test::Boundary;
using test::make_scene;
using test::ScratchDir;
using Rng = std::mt19937_64;

using dem::pipeline::test::pick;

CheckpointExtras fuzz_extras() {
  CheckpointExtras extras;
  extras.experiment = "fuzz";
  extras.kind = "cyclic";
  extras.controller = {{"direction", 1}, {"reversals", 3}, {"tau_target", 2.5e4}};
  extras.events = {{{"stage", "specimen"}, {"output_state_hash", std::string(64, 'a')}},
                   {{"stage", "cyclic"}, {"steps", 20}, {"arguments", {{"cyclic.csr", 0.25}}}}};
  for (int k = 0; k < 3; ++k)
    extras.series.push_back(
        {"stage" + std::to_string(k), {"step", "p", "tau"}, {{1.0 * k, 1e5, 2e3}, {2.0, 1e5, 0}}});
  extras.model = {{"normal", {{"name", "linear_spring"}, {"kn", 3.3e4}}}};
  return extras;
}

// Removes, then writes: ext4 flushes a file that was truncated and rewritten when it is closed
// (milliseconds per case), but not a new one.
void write_bytes(const std::string& path, const std::string& bytes) {
  std::filesystem::remove(path);
  std::ofstream(path, std::ios::binary)
      .write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
}

// --- Wrong datasets, made with the HDF5 C API --------------------------------------------------

struct H5Object {
  std::string path;
  bool dataset;
};

// Every group and dataset below the root, and every attribute (object, name).
void list_objects(hid_t file, const std::string& group, std::vector<H5Object>& objects) {
  const hid_t g = H5Gopen2(file, group.c_str(), H5P_DEFAULT);
  H5G_info_t info;
  H5Gget_info(g, &info);
  for (hsize_t i = 0; i < info.nlinks; ++i) {
    char name[256];
    H5Lget_name_by_idx(g, ".", H5_INDEX_NAME, H5_ITER_INC, i, name, sizeof name, H5P_DEFAULT);
    const std::string path = (group == "/" ? "/" : group + "/") + name;
    const hid_t object = H5Oopen(file, path.c_str(), H5P_DEFAULT);
    const bool is_dataset = H5Iget_type(object) == H5I_DATASET;
    H5Oclose(object);
    objects.push_back({path, is_dataset});
    if (!is_dataset) list_objects(file, path, objects);
  }
  H5Gclose(g);
}

std::vector<std::string> attribute_names(hid_t file, const std::string& object) {
  std::vector<std::string> names;
  const hid_t o = H5Oopen(file, object.c_str(), H5P_DEFAULT);
  H5Aiterate2(
      o, H5_INDEX_NAME, H5_ITER_INC, nullptr,
      [](hid_t, const char* name, const H5A_info_t*, void* out) -> herr_t {
        static_cast<std::vector<std::string>*>(out)->push_back(name);
        return 0;
      },
      &names);
  H5Oclose(o);
  return names;
}

struct RawDataset {
  hid_t type = -1;  // stored type (caller closes)
  std::vector<hsize_t> dims;
  std::vector<unsigned char> bytes;
};

RawDataset read_raw(hid_t file, const std::string& path) {
  RawDataset raw;
  const hid_t d = H5Dopen2(file, path.c_str(), H5P_DEFAULT);
  const hid_t space = H5Dget_space(d);
  raw.type = H5Dget_type(d);
  raw.dims.resize(static_cast<size_t>(std::max(H5Sget_simple_extent_ndims(space), 0)));
  H5Sget_simple_extent_dims(space, raw.dims.data(), nullptr);
  const hssize_t points = H5Sget_simple_extent_npoints(space);
  raw.bytes.resize(static_cast<size_t>(points) * H5Tget_size(raw.type));
  if (points > 0) H5Dread(d, raw.type, H5S_ALL, H5S_ALL, H5P_DEFAULT, raw.bytes.data());
  H5Sclose(space);
  H5Dclose(d);
  return raw;
}

// Replaces the dataset at `path` by one of type `stored` and shape `dims` (rank 0: scalar;
// null: H5S_NULL), written from `data` of `memory` type when given (HDF5 converts numbers).
void replace_dataset(hid_t file, const std::string& path, hid_t stored,
                     const std::vector<hsize_t>& dims, hid_t memory, const void* data,
                     bool null_space = false) {
  H5Ldelete(file, path.c_str(), H5P_DEFAULT);
  const hid_t space = null_space ? H5Screate(H5S_NULL)
                      : dims.empty()
                          ? H5Screate(H5S_SCALAR)
                          : H5Screate_simple(static_cast<int>(dims.size()), dims.data(), nullptr);
  const hid_t d =
      H5Dcreate2(file, path.c_str(), stored, space, H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT);
  if (data && !null_space) H5Dwrite(d, memory, H5S_ALL, H5S_ALL, H5P_DEFAULT, data);
  H5Dclose(d);
  H5Sclose(space);
}

hid_t variable_string_type() {
  const hid_t type = H5Tcopy(H5T_C_S1);
  H5Tset_size(type, H5T_VARIABLE);
  return type;
}

// One structural edit of a dataset; `variant` picks which. Returns a description.
std::string edit_dataset(hid_t file, const std::string& path, size_t variant, Rng& rng) {
  RawDataset raw = read_raw(file, path);
  const bool text = H5Tget_class(raw.type) == H5T_STRING;
  const size_t width = H5Tget_size(raw.type);
  std::string what;
  std::vector<hsize_t> dims = raw.dims;
  switch (variant) {
    case 0:
      H5Ldelete(file, path.c_str(), H5P_DEFAULT);
      what = "deleted";
      break;
    case 1:
      H5Lmove(file, path.c_str(), file, (path + "_renamed").c_str(), H5P_DEFAULT, H5P_DEFAULT);
      what = "renamed";
      break;
    case 2:
    case 3: {  // one row fewer or more (zero-filled)
      if (dims.empty()) dims = {1};
      const size_t row_bytes = dims[0] ? raw.bytes.size() / dims[0] : width;
      if (variant == 2 && dims[0] > 0) {
        --dims[0];
      } else {
        ++dims[0];
      }
      raw.bytes.resize(static_cast<size_t>(dims[0]) * row_bytes, 0);
      replace_dataset(file, path, raw.type, dims, raw.type, raw.bytes.data());
      what = variant == 2 ? "one row fewer" : "one row more";
      break;
    }
    case 4: {  // another element type, values converted where HDF5 can
      static const hid_t numeric[] = {H5T_IEEE_F32LE, H5T_IEEE_F64LE, H5T_STD_I8LE,  H5T_STD_I32LE,
                                      H5T_STD_I64LE,  H5T_STD_U8LE,   H5T_STD_U16LE, H5T_STD_U32LE,
                                      H5T_STD_U64LE,  H5T_IEEE_F64BE, H5T_STD_I32BE};
      const size_t choice = pick(rng, std::size(numeric) + 1);
      if (choice == std::size(numeric) && !text) {  // numbers stored as text
        const hid_t type = variable_string_type();
        replace_dataset(file, path, type, dims, -1, nullptr);
        H5Tclose(type);
        what = "numbers as text";
      } else if (choice == std::size(numeric)) {  // the same text, variable-length (as h5py)
        const hid_t type = variable_string_type();
        std::vector<std::string> texts;
        std::vector<const char*> pointers;
        const size_t count = raw.bytes.size() / width;
        for (size_t i = 0; i < count; ++i)
          texts.emplace_back(
              reinterpret_cast<const char*>(raw.bytes.data()) + i * width,
              strnlen(reinterpret_cast<const char*>(raw.bytes.data()) + i * width, width));
        for (const std::string& t : texts) pointers.push_back(t.c_str());
        replace_dataset(file, path, type, dims, type, pointers.data());
        H5Tclose(type);
        what = "text as variable-length strings";
      } else {
        const hid_t stored = numeric[choice];
        replace_dataset(file, path, stored, dims, raw.type, text ? nullptr : raw.bytes.data());
        what = "retyped (" + std::to_string(choice) + ")";
      }
      break;
    }
    case 5: {  // another rank: [N] -> [N,1], [N,3] -> [3N], scalar -> [1,1]
      if (dims.empty()) {
        dims = {1, 1};
      } else if (dims.size() == 1) {
        dims = {dims[0], 1};
      } else {
        dims = {dims[0] * dims[1]};
      }
      replace_dataset(file, path, raw.type, dims, raw.type, raw.bytes.data());
      what = "reshaped";
      break;
    }
    case 6: {  // [N,3] -> [N,2] (the first two columns' bytes), [N] -> [N/2, 2]
      if (dims.size() == 2) {
        dims[1] = dims[1] > 1 ? dims[1] - 1 : 2;
      } else if (dims.size() == 1) {
        dims = {dims[0] / 2, 2};
      } else {
        dims = {2};
      }
      size_t count = 1;
      for (hsize_t d : dims) count *= d;
      raw.bytes.resize(count * width, 0);
      replace_dataset(file, path, raw.type, dims, raw.type, raw.bytes.data());
      what = "wrong columns";
      break;
    }
    case 7:
      replace_dataset(file, path, raw.type, dims, raw.type, nullptr, true);
      what = "null dataspace";
      break;
    case 8: {
      H5Ldelete(file, path.c_str(), H5P_DEFAULT);
      H5Gclose(H5Gcreate2(file, path.c_str(), H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT));
      what = "a group in its place";
      break;
    }
    default: {  // one value set to an extreme of its type (NaN, max, ...)
      if (raw.bytes.empty()) {
        what = "extreme value in an empty dataset (no change)";
        break;
      }
      const size_t count = raw.bytes.size() / width;
      unsigned char* element = raw.bytes.data() + pick(rng, count) * width;
      if (H5Tget_class(raw.type) == H5T_FLOAT) {
        static const double extremes[] = {std::numeric_limits<double>::quiet_NaN(),
                                          std::numeric_limits<double>::infinity(), -1e308, 0.0};
        const double value = extremes[pick(rng, std::size(extremes))];
        std::memcpy(element, &value, sizeof value);
      } else {
        std::memset(element, pick(rng, 2) ? 0xff : 0x7f, width);
      }
      replace_dataset(file, path, raw.type, dims, raw.type, raw.bytes.data());
      what = "an extreme value";
      break;
    }
  }
  H5Tclose(raw.type);
  return what;
}

// One edit of the attribute `name` of `object`; `variant` picks which.
std::string edit_attribute(hid_t file, const std::string& object, const std::string& name,
                           size_t variant) {
  const hid_t o = H5Oopen(file, object.c_str(), H5P_DEFAULT);
  H5Adelete(o, name.c_str());
  if (variant == 0) {
    H5Oclose(o);
    return "deleted";
  }
  std::string what;
  hid_t type = -1, space = H5Screate(H5S_SCALAR);
  unsigned char value[16] = {};
  switch (variant) {
    case 1:
      type = H5Tcopy(H5T_C_S1);
      H5Tset_size(type, 3);
      std::memcpy(value, "1.5", 3);
      what = "as text";
      break;
    case 2: {
      type = H5Tcopy(H5T_IEEE_F64LE);
      const double v = std::numeric_limits<double>::quiet_NaN();
      std::memcpy(value, &v, sizeof v);
      what = "NaN";
      break;
    }
    case 3: {
      type = H5Tcopy(H5T_STD_I64LE);
      const int64_t v = std::numeric_limits<int64_t>::min();
      std::memcpy(value, &v, sizeof v);
      what = "most negative int64";
      break;
    }
    case 4: {
      type = H5Tcopy(H5T_STD_U64LE);
      const uint64_t v = std::numeric_limits<uint64_t>::max();
      std::memcpy(value, &v, sizeof v);
      what = "largest uint64";
      break;
    }
    default: {
      type = H5Tcopy(H5T_STD_I64LE);
      H5Sclose(space);
      const hsize_t two = 2;
      space = H5Screate_simple(1, &two, nullptr);
      what = "two values";
      break;
    }
  }
  const hid_t a = H5Acreate2(o, name.c_str(), type, space, H5P_DEFAULT, H5P_DEFAULT);
  H5Awrite(a, type, value);
  H5Aclose(a);
  H5Sclose(space);
  H5Tclose(type);
  H5Oclose(o);
  return what;
}
constexpr size_t attribute_variants = 6;

// HDF5's automatic error printing, off while the test itself edits files: what the test checks
// is that the checkpoint reader keeps stderr clean on its own.
class QuietHdf5 {
 public:
  QuietHdf5() {
    H5Eget_auto2(H5E_DEFAULT, &function_, &data_);
    H5Eset_auto2(H5E_DEFAULT, nullptr, nullptr);
  }
  ~QuietHdf5() { H5Eset_auto2(H5E_DEFAULT, function_, data_); }
  QuietHdf5(const QuietHdf5&) = delete;
  QuietHdf5& operator=(const QuietHdf5&) = delete;

 private:
  H5E_auto2_t function_ = nullptr;
  void* data_ = nullptr;
};

// Sends stderr (fd 2) to a file while alive; text() is what was written there.
class CapturedStderr {
 public:
  explicit CapturedStderr(std::string path) : path_(std::move(path)) {
    std::fflush(stderr);
    saved_ = ::dup(2);
    const int fd = ::open(path_.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
    ::dup2(fd, 2);
    ::close(fd);
  }
  ~CapturedStderr() { restore(); }
  CapturedStderr(const CapturedStderr&) = delete;
  CapturedStderr& operator=(const CapturedStderr&) = delete;
  std::string text() {
    restore();
    return test::read_whole_file(path_);
  }

 private:
  void restore() {
    if (saved_ < 0) return;
    std::fflush(stderr);
    ::dup2(saved_, 2);
    ::close(saved_);
    saved_ = -1;
  }
  std::string path_;
  int saved_ = -1;
};

bool same_extras(const CheckpointExtras& a, const CheckpointExtras& b) {
  if (a.experiment != b.experiment || a.kind != b.kind || a.controller != b.controller ||
      a.events != b.events || a.model != b.model || a.series.size() != b.series.size())
    return false;
  for (size_t k = 0; k < a.series.size(); ++k) {
    const auto& x = a.series[k];
    const auto& y = b.series[k];
    if (x.name != y.name || x.columns != y.columns || x.rows.size() != y.rows.size()) return false;
    for (size_t r = 0; r < x.rows.size(); ++r)
      if (x.rows[r].size() != y.rows[r].size() ||
          std::memcmp(x.rows[r].data(), y.rows[r].data(), x.rows[r].size() * sizeof(double)))
        return false;
  }
  return true;
}

class Tally {
 public:
  Tally(const std::string& original_hash, const CheckpointExtras& original_extras,
        uint64_t original_rebuilds)
      : hash_(original_hash), extras_(original_extras), rebuilds_(original_rebuilds) {}

  // Reads `path` and files the outcome under `family`; fails the test on a forbidden one.
  void run(const std::string& family, const std::string& path, const std::string& what) {
    ++total_;
    std::string outcome;
    try {
      const LoadedCheckpoint loaded = read_checkpoint(path);
      if (loaded.state_hash != hash_) {
        ADD_FAILURE() << family << " (" << what << "): loaded a different state "
                      << loaded.state_hash;
        outcome = "FORBIDDEN: a different state";
      } else if (!same_extras(loaded.extras, extras_) || loaded.system.rebuild_count != rebuilds_) {
        ADD_FAILURE() << family << " (" << what << "): the state is intact but the extras differ";
        outcome = "FORBIDDEN: the same state with different extras";
      } else {
        outcome = "loaded, identical to the original";
      }
    } catch (const std::exception& e) {
      const std::string message = e.what();
      EXPECT_EQ(message.rfind(path + ": ", 0), 0u) << family << " (" << what << "): " << message;
      EXPECT_EQ(message.find('\n'), std::string::npos)
          << family << " (" << what << "): not one line: " << message;
      EXPECT_GT(message.size(), path.size() + 2) << family << " (" << what << ")";
      outcome = "refused: " + category(message);
      if (examples_[family + outcome].empty()) examples_[family + outcome] = message;
    } catch (...) {
      ADD_FAILURE() << family << " (" << what << "): a non-standard exception";
      outcome = "FORBIDDEN: a non-standard exception";
    }
    ++counts_[family][outcome];
  }

  int total() const { return total_; }
  int count(const std::string& family, const std::string& outcome) const {
    const auto f = counts_.find(family);
    if (f == counts_.end()) return 0;
    const auto o = f->second.find(outcome);
    return o == f->second.end() ? 0 : o->second;
  }
  void report(::testing::Test& test) const {
    std::cout << "checkpoint fuzz: " << total_ << " cases\n";
    for (const auto& [family, outcomes] : counts_) {
      int sum = 0;
      for (const auto& [outcome, n] : outcomes) sum += n;
      std::cout << "  " << family << ": " << sum << "\n";
      for (const auto& [outcome, n] : outcomes) {
        std::cout << "    " << n << "  " << outcome << "\n";
        const auto example = examples_.find(family + outcome);
        if (example != examples_.end()) std::cout << "        e.g. " << example->second << "\n";
        std::string key = family + ": " + outcome;
        for (char& c : key)
          if (!std::isalnum(static_cast<unsigned char>(c))) c = '_';
        test.RecordProperty(key, n);
      }
    }
  }

 private:
  static std::string category(const std::string& message) {
    if (message.find("not an HDF5 file") != std::string::npos ||
        message.find("cannot open as HDF5") != std::string::npos)
      return "not openable as HDF5";
    if (message.find("stored state hash") != std::string::npos) return "state hash mismatch";
    if (message.find("stored extras hash") != std::string::npos) return "extras hash mismatch";
    return "schema or consistency check";
  }
  std::string hash_;
  CheckpointExtras extras_;
  uint64_t rebuilds_;
  int total_ = 0;
  std::map<std::string, std::map<std::string, int>> counts_;
  std::map<std::string, std::string> examples_;
};

TEST(CheckpointFuzz, DamagedFilesAreRefusedCleanlyOrLoadTheOriginalState) {
  ScratchDir dir;
  const std::string intact = dir.file("intact.h5");
  System s = make_scene(Boundary::walls);
  s.run(20);
  const CheckpointExtras extras = fuzz_extras();
  write_checkpoint(intact, s, extras);
  const LoadedCheckpoint original = read_checkpoint(intact);
  ASSERT_EQ(original.state_hash, state_hash(s));
  ASSERT_TRUE(same_extras(original.extras, extras));
  const std::string bytes = test::read_whole_file(intact);
  const std::string damaged = dir.file("damaged.h5");

  Tally tally(original.state_hash, extras, s.rebuild_count);
  Rng rng(20240611);
  CapturedStderr captured(dir.file("stderr.txt"));

  // 1..8 bytes anywhere, each XORed with a non-zero value. With the cuts and the edits below,
  // more than 10^4 cases: the practice of the most trusted codes per input class.
  for (int trial = 0; trial < 8000; ++trial) {
    std::string copy = bytes;
    const size_t flips = 1 + pick(rng, 8);
    for (size_t b = 0; b < flips; ++b)
      copy[pick(rng, copy.size())] ^= static_cast<char>(1 + pick(rng, 255));
    write_bytes(damaged, copy);
    tally.run("byte flips", damaged, "trial " + std::to_string(trial));
  }
  // Cut anywhere, from an empty file to one byte short.
  for (int trial = 0; trial < 1500; ++trial) {
    const size_t length = pick(rng, bytes.size());
    write_bytes(damaged, bytes.substr(0, length));
    tally.run("truncations", damaged, "to " + std::to_string(length) + " bytes");
  }
  // Every dataset, group and attribute of the file, edited every way.
  std::vector<H5Object> objects;
  {
    QuietHdf5 quiet;
    const hid_t f = H5Fopen(intact.c_str(), H5F_ACC_RDONLY, H5P_DEFAULT);
    list_objects(f, "/", objects);
    objects.push_back({"/", false});  // for the root's attributes (none today)
    H5Fclose(f);
  }
  const auto edited = [&](const std::function<std::string(hid_t)>& edit) {
    QuietHdf5 quiet;
    write_bytes(damaged, bytes);
    const hid_t f = H5Fopen(damaged.c_str(), H5F_ACC_RDWR, H5P_DEFAULT);
    const std::string what = edit(f);
    H5Fclose(f);
    return what;
  };
  for (const H5Object& object : objects) {
    if (object.path != "/") {
      const size_t variants = object.dataset ? 10 : 2;  // groups: deleted, renamed
      for (size_t v = 0; v < variants; ++v) {
        const std::string what = edited([&](hid_t f) {
          if (!object.dataset && v == 0) {
            H5Ldelete(f, object.path.c_str(), H5P_DEFAULT);
            return std::string("deleted");
          }
          if (!object.dataset) {
            H5Lmove(f, object.path.c_str(), f, (object.path + "_renamed").c_str(), H5P_DEFAULT,
                    H5P_DEFAULT);
            return std::string("renamed");
          }
          return edit_dataset(f, object.path, v, rng);
        });
        tally.run(object.dataset ? "wrong datasets" : "wrong groups", damaged,
                  object.path + " " + what);
      }
    }
    std::vector<std::string> names;
    {
      QuietHdf5 quiet;
      const hid_t f = H5Fopen(intact.c_str(), H5F_ACC_RDONLY, H5P_DEFAULT);
      names = attribute_names(f, object.path);
      H5Fclose(f);
    }
    for (const std::string& name : names)
      for (size_t v = 0; v < attribute_variants; ++v) {
        const std::string what =
            edited([&](hid_t f) { return edit_attribute(f, object.path, name, v); });
        tally.run("wrong attributes", damaged, object.path + "@" + name + " " + what);
      }
  }

  const std::string printed = captured.text();
  EXPECT_EQ(printed, "") << "the reader printed to stderr";
  tally.report(*this);
  EXPECT_GE(tally.total(), 10000);
  EXPECT_GT(tally.count("byte flips", "refused: state hash mismatch"), 0);
  EXPECT_GT(tally.count("byte flips", "refused: extras hash mismatch"), 0);
  EXPECT_GT(tally.count("truncations", "refused: not openable as HDF5"), 0);
}

// The extras (series, provenance, controller, model) are covered by their own hash: the state
// hash leaves them out and HDF5 does not checksum raw data.
TEST(CheckpointExtrasHash, AnAlteredSeriesValueIsRefused) {
  ScratchDir dir;
  const std::string path = dir.file("series.h5");
  write_checkpoint(path, make_scene(Boundary::periodic), fuzz_extras());
  {
    hdf5::File f = hdf5::File::open_read_write(path);
    hdf5::DoubleMatrix table = f.read_matrix("/series/1_stage1");
    table.values[4] = std::nextafter(table.values[4], 0.0);
    f.write_matrix("/series/1_stage1", table);
    f.set_string_attribute("/series/1_stage1", "name", "stage1");
    f.set_string_attribute("/series/1_stage1", "columns", "step,p,tau");
    f.close();
  }
  try {
    read_checkpoint(path);
    ADD_FAILURE() << "an altered series value was accepted";
  } catch (const std::runtime_error& e) {
    EXPECT_EQ(std::string(e.what()).rfind(path + ": stored extras hash ", 0), 0u) << e.what();
  }
}

TEST(CheckpointExtrasHash, FilesWrittenBeforeItStillLoad) {
  ScratchDir dir;
  const std::string path = dir.file("old.h5");
  const System s = make_scene(Boundary::walls);
  write_checkpoint(path, s, fuzz_extras());
  {
    QuietHdf5 quiet;
    const hid_t f = H5Fopen(path.c_str(), H5F_ACC_RDWR, H5P_DEFAULT);
    ASSERT_GE(H5Adelete_by_name(f, "/meta", "extras_hash", H5P_DEFAULT), 0);
    H5Fclose(f);
  }
  const LoadedCheckpoint loaded = read_checkpoint(path);
  EXPECT_EQ(loaded.state_hash, state_hash(s));
  EXPECT_TRUE(same_extras(loaded.extras, fuzz_extras()));
}

// A full disk, simulated by a file size limit far below the checkpoint's size: a clear error
// naming the reason, the previous file intact, no temporary, and no crash when HDF5 shuts down
// at exit (this test executable exits normally afterwards).
TEST(CheckpointDiskFull, AFileSizeLimitIsAClearErrorAndLeavesThePreviousFile) {
  ScratchDir dir;
  const std::string path = dir.file("full.h5");
  const System s = make_scene(Boundary::walls);
  write_checkpoint(path, s, fuzz_extras());
  const std::string before = test::read_whole_file(path);
  System later = s;
  later.run(5);

  struct rlimit saved {};
  ASSERT_EQ(::getrlimit(RLIMIT_FSIZE, &saved), 0);
  void (*saved_handler)(int) = std::signal(SIGXFSZ, SIG_IGN);
  struct rlimit limited = saved;
  limited.rlim_cur = 4096;
  ASSERT_EQ(::setrlimit(RLIMIT_FSIZE, &limited), 0);
  std::string error;
  try {
    write_checkpoint(path, later, fuzz_extras());
  } catch (const std::runtime_error& e) {
    error = e.what();
  }
  ::setrlimit(RLIMIT_FSIZE, &saved);
  std::signal(SIGXFSZ, saved_handler);

  EXPECT_EQ(error, path + ": cannot write the file (File too large)");
  EXPECT_EQ(test::read_whole_file(path), before);
  EXPECT_FALSE(std::filesystem::exists(temporary_path_for(path)));
  EXPECT_EQ(read_checkpoint(path).state_hash, state_hash(s));
}

}  // namespace
}  // namespace dem::pipeline
