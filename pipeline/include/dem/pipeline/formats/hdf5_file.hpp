#pragma once
// A small RAII wrapper over the HDF5 C API: one file, absolute object paths ("/particles/x"),
// typed 1-D and [N,3] datasets, string datasets and scalar attributes. Every failure throws
// std::runtime_error of the form "<file>: <object>: <problem>", e.g.
// "checkpoint.h5: dataset /particles/radius: missing"; nothing is printed by HDF5 itself.
// Files are written so that damage is detected rather than crashing HDF5: the 1.8 file format
// (checksummed metadata), links and attributes kept in the object headers, text fixed-length.
#include <cstdint>
#include <optional>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include "dem/types.hpp"

namespace dem::pipeline::hdf5 {

// A row-major table of doubles: values[r * cols + c].
struct DoubleMatrix {
  size_t rows = 0, cols = 0;
  std::vector<double> values;
};

class File {
 public:
  // Creates `path`, replacing any file there. `label` names the file in error messages (the
  // path by default): a file written under a temporary name is reported by its final name.
  // The content is built in memory and written to `path` by close() with plain POSIX writes,
  // so that a full disk or a file size limit is an error naming the reason; HDF5 itself crashes
  // at exit on a file whose writes failed (1.10).
  static File create(const std::string& path, const std::string& label = "");
  static File open_read_only(const std::string& path);
  static File open_read_write(const std::string& path);

  ~File();  // closes quietly; call close() to learn whether closing succeeded
  File(File&& other) noexcept;
  File& operator=(File&& other) noexcept;
  File(const File&) = delete;
  File& operator=(const File&) = delete;

  // Closes the file, flushing what HDF5 still buffers (a created file: writing it to disk);
  // throws when that fails.
  void close();
  const std::string& label() const { return label_; }

  // Groups. Writing a dataset creates the groups above it, so this is needed only for empty
  // groups or for groups that carry attributes before any dataset.
  void create_group(const std::string& path);
  bool exists(const std::string& path) const;
  // Names of the links directly inside a group, in ascending name order.
  std::vector<std::string> children(const std::string& group) const;

  // 1-D datasets. T is one of double, int32_t, uint32_t, uint64_t, uint8_t. Writing replaces an
  // existing dataset of that path. Reading checks the rank, the element type (no narrowing
  // conversion) and, when given, the length.
  template <class T>
  void write_vector(const std::string& path, const std::vector<T>& values);
  template <class T>
  std::vector<T> read_vector(const std::string& path,
                             std::optional<size_t> expected_size = std::nullopt) const;

  // [N,3] datasets, one row per vector.
  void write_vec3s(const std::string& path, const std::vector<Vec3>& rows);
  std::vector<Vec3> read_vec3s(const std::string& path,
                               std::optional<size_t> expected_rows = std::nullopt) const;
  void write_images(const std::string& path, const std::vector<Image>& rows);
  std::vector<Image> read_images(const std::string& path,
                                 std::optional<size_t> expected_rows = std::nullopt) const;

  // [rows, cols] double dataset.
  void write_matrix(const std::string& path, const DoubleMatrix& matrix);
  DoubleMatrix read_matrix(const std::string& path) const;

  // UTF-8 text: a scalar string dataset, or a 1-D dataset of strings. Written as fixed-length,
  // NUL-padded strings (the widest text sets the width); variable-length strings, as other
  // tools write them, are read too. Text must not contain NUL.
  void write_string(const std::string& path, std::string_view text);
  std::string read_string(const std::string& path) const;
  void write_strings(const std::string& path, const std::vector<std::string>& texts);
  std::vector<std::string> read_strings(const std::string& path) const;

  // Scalar attributes of an existing group or dataset (strings as above). Setting replaces an
  // existing attribute.
  bool has_attribute(const std::string& object, const std::string& name) const;
  void set_string_attribute(const std::string& object, const std::string& name,
                            std::string_view value);
  void set_double_attribute(const std::string& object, const std::string& name, double value);
  void set_int64_attribute(const std::string& object, const std::string& name, int64_t value);
  void set_uint64_attribute(const std::string& object, const std::string& name, uint64_t value);
  std::string string_attribute(const std::string& object, const std::string& name) const;
  double double_attribute(const std::string& object, const std::string& name) const;
  int64_t int64_attribute(const std::string& object, const std::string& name) const;
  uint64_t uint64_attribute(const std::string& object, const std::string& name) const;

 private:
  File(int64_t id, std::string label, int descriptor = -1)
      : id_(id), descriptor_(descriptor), label_(std::move(label)) {}
  static File open(const std::string& path, unsigned flags);
  void release() noexcept;  // closes without writing or reporting anything
  int64_t id_ = -1;         // hid_t of the open file; -1 once closed
  int descriptor_ = -1;     // a created file: where close() writes the in-memory image
  std::string label_;
};

}  // namespace dem::pipeline::hdf5
