#include "dem/pipeline/formats/hdf5_file.hpp"

#include <fcntl.h>
#include <hdf5.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstring>
#include <stdexcept>
#include <type_traits>
#include <utility>

namespace dem::pipeline::hdf5 {

static_assert(std::is_same_v<hid_t, int64_t>, "File stores its hid_t as int64_t");

namespace {

// Owns one HDF5 identifier (dataset, dataspace, datatype, attribute, group, property list).
class Handle {
 public:
  using Closer = herr_t (*)(hid_t);
  Handle(hid_t id, Closer closer) : id_(id), closer_(closer) {}
  ~Handle() {
    if (id_ >= 0) closer_(id_);
  }
  Handle(Handle&& other) noexcept : id_(std::exchange(other.id_, -1)), closer_(other.closer_) {}
  Handle(const Handle&) = delete;
  Handle& operator=(const Handle&) = delete;
  Handle& operator=(Handle&&) = delete;
  hid_t get() const { return id_; }
  bool valid() const { return id_ >= 0; }

 private:
  hid_t id_;
  Closer closer_;
};

// HDF5 prints its error stack to stderr by default; we report errors ourselves, with names.
void silence_automatic_error_printing() {
  H5Eset_auto2(H5E_DEFAULT, nullptr, nullptr);
}

// The innermost message on HDF5's error stack, i.e. why the last failing call failed in HDF5's
// own words. Must run before the next HDF5 call, which clears the stack.
std::string hdf5_reason() {
  std::string reason;
  H5Ewalk2(
      H5E_DEFAULT, H5E_WALK_UPWARD,
      [](unsigned depth, const H5E_error2_t* error, void* out) -> herr_t {
        if (depth == 0 && error->desc) *static_cast<std::string*>(out) = error->desc;
        return 0;
      },
      &reason);
  // A failed system call is described with a dozen fields (time, buffer address, byte counts);
  // the system's own reason is what the user needs.
  const std::string marker = "error message = '";
  const size_t at = reason.find(marker);
  if (at != std::string::npos) {
    const size_t start = at + marker.size();
    const size_t end = reason.find('\'', start);
    reason = reason.substr(start, end == std::string::npos ? std::string::npos : end - start);
  }
  return reason;
}

[[noreturn]] void raise(const std::string& label, const std::string& object,
                        const std::string& problem) {
  throw std::runtime_error(label + ": " + (object.empty() ? "" : object + ": ") + problem);
}

// As raise(), with HDF5's reason for the failure of the call just made.
[[noreturn]] void raise_hdf5(const std::string& label, const std::string& object,
                             const std::string& problem) {
  const std::string reason = hdf5_reason();
  raise(label, object, reason.empty() ? problem : problem + " (" + reason + ")");
}

template <class T>
struct Element;
template <>
struct Element<double> {
  static hid_t memory() { return H5T_NATIVE_DOUBLE; }
  static hid_t stored() { return H5T_IEEE_F64LE; }
  static constexpr H5T_class_t type_class = H5T_FLOAT;
  static constexpr bool is_signed = true;
  static constexpr const char* name = "64-bit floats";
};
template <>
struct Element<int32_t> {
  static hid_t memory() { return H5T_NATIVE_INT32; }
  static hid_t stored() { return H5T_STD_I32LE; }
  static constexpr H5T_class_t type_class = H5T_INTEGER;
  static constexpr bool is_signed = true;
  static constexpr const char* name = "signed integers of at most 32 bits";
};
template <>
struct Element<int64_t> {
  static hid_t memory() { return H5T_NATIVE_INT64; }
  static hid_t stored() { return H5T_STD_I64LE; }
  static constexpr H5T_class_t type_class = H5T_INTEGER;
  static constexpr bool is_signed = true;
  static constexpr const char* name = "signed integers of at most 64 bits";
};
template <>
struct Element<uint8_t> {
  static hid_t memory() { return H5T_NATIVE_UINT8; }
  static hid_t stored() { return H5T_STD_U8LE; }
  static constexpr H5T_class_t type_class = H5T_INTEGER;
  static constexpr bool is_signed = false;
  static constexpr const char* name = "unsigned 8-bit integers";
};
template <>
struct Element<uint32_t> {
  static hid_t memory() { return H5T_NATIVE_UINT32; }
  static hid_t stored() { return H5T_STD_U32LE; }
  static constexpr H5T_class_t type_class = H5T_INTEGER;
  static constexpr bool is_signed = false;
  static constexpr const char* name = "unsigned integers of at most 32 bits";
};
template <>
struct Element<uint64_t> {
  static hid_t memory() { return H5T_NATIVE_UINT64; }
  static hid_t stored() { return H5T_STD_U64LE; }
  static constexpr H5T_class_t type_class = H5T_INTEGER;
  static constexpr bool is_signed = false;
  static constexpr const char* name = "unsigned integers of at most 64 bits";
};

std::string describe_type(hid_t type) {
  const size_t bytes = H5Tget_size(type);
  switch (H5Tget_class(type)) {
    case H5T_INTEGER:
      return std::string(H5Tget_sign(type) == H5T_SGN_NONE ? "unsigned" : "signed") + " " +
             std::to_string(8 * bytes) + "-bit integers";
    case H5T_FLOAT:
      return std::to_string(8 * bytes) + "-bit floats";
    case H5T_STRING:
      return "text";
    case H5T_COMPOUND:
      return "compound records";
    default:
      return "values of an unsupported type";
  }
}

// Accepts a stored type that converts to T without loss: same class and signedness, no wider.
template <class T>
void check_element_type(hid_t stored, const std::string& label, const std::string& object) {
  const bool same_class = H5Tget_class(stored) == Element<T>::type_class;
  bool fits = same_class && H5Tget_size(stored) <= sizeof(T);
  if (fits && Element<T>::type_class == H5T_INTEGER)
    fits = (H5Tget_sign(stored) != H5T_SGN_NONE) == Element<T>::is_signed;
  if (!fits)
    raise(label, object,
          "holds " + describe_type(stored) + ", expected " + std::string(Element<T>::name));
}

std::string shape_text(const std::vector<hsize_t>& dims) {
  if (dims.empty()) return "scalar";
  std::string out = "[";
  for (size_t d = 0; d < dims.size(); ++d) {
    if (d > 0) out += ',';
    out += std::to_string(static_cast<unsigned long long>(dims[d]));
  }
  out += ']';
  return out;
}

void check_absolute(const std::string& label, const std::string& path) {
  if (path.empty() || path[0] != '/' || (path.size() > 1 && path.back() == '/') ||
      path.find("//") != std::string::npos)
    raise(label, path.empty() ? "\"\"" : path, "not an absolute HDF5 path like /group/name");
}

// True when every link on the way to `path` exists (H5Lexists needs the parents to exist).
bool link_exists(hid_t file, const std::string& path) {
  if (path == "/") return true;
  for (size_t slash = path.find('/', 1);; slash = path.find('/', slash + 1)) {
    const std::string prefix = path.substr(0, slash);
    if (H5Lexists(file, prefix.c_str(), H5P_DEFAULT) <= 0) return false;
    if (slash == std::string::npos) return true;
  }
}

struct OpenDataset {
  Handle dataset, space, type;
  std::vector<hsize_t> dims;
  size_t count() const {
    size_t n = 1;
    for (hsize_t d : dims) n *= static_cast<size_t>(d);
    return n;
  }
};

OpenDataset open_dataset(hid_t file, const std::string& label, const std::string& path) {
  check_absolute(label, path);
  const std::string object = "dataset " + path;
  if (!link_exists(file, path)) raise(label, object, "missing");
  Handle dataset(H5Dopen2(file, path.c_str(), H5P_DEFAULT), H5Dclose);
  if (!dataset.valid()) raise_hdf5(label, object, "cannot open as a dataset");
  Handle space(H5Dget_space(dataset.get()), H5Sclose);
  Handle type(H5Dget_type(dataset.get()), H5Tclose);
  if (!space.valid() || !type.valid()) raise_hdf5(label, object, "cannot read its shape or type");
  const int rank = H5Sget_simple_extent_ndims(space.get());
  if (rank < 0) raise_hdf5(label, object, "cannot read its shape");
  if (H5Sget_simple_extent_type(space.get()) == H5S_NULL) raise(label, object, "holds no data");
  std::vector<hsize_t> dims(static_cast<size_t>(rank));
  if (rank > 0 && H5Sget_simple_extent_dims(space.get(), dims.data(), nullptr) < 0)
    raise_hdf5(label, object, "cannot read its shape");
  return {std::move(dataset), std::move(space), std::move(type), std::move(dims)};
}

void require_shape(const std::string& label, const std::string& path,
                   const std::vector<hsize_t>& dims, size_t rank, std::optional<size_t> rows,
                   std::optional<size_t> cols, const std::string& expected) {
  bool ok = dims.size() == rank;
  if (ok && rows) ok = dims[0] == *rows;
  if (ok && cols) ok = dims[1] == *cols;
  if (!ok)
    raise(label, "dataset " + path, "has shape " + shape_text(dims) + ", expected " + expected);
}

std::string expected_rows_text(std::optional<size_t> rows, const char* suffix) {
  std::string text = "[";
  text += rows ? std::to_string(*rows) : std::string("N");
  text += suffix;
  text += ']';
  return text;
}

// Links and attributes stay "compact", in the checksummed object headers, however many there
// are. The "dense" storage HDF5 switches to beyond 8 lives in a fractal heap whose blocks carry
// no checksum, and HDF5 1.10 crashes on some damaged ones instead of reporting an error.
constexpr unsigned compact_limit = 65535;  // the largest threshold HDF5 accepts

void keep_links_compact(hid_t group_or_file_creation) {
  if (H5Pset_link_phase_change(group_or_file_creation, compact_limit, compact_limit) < 0)
    throw std::runtime_error("HDF5: cannot keep group links compact");
}

void keep_attributes_compact(hid_t object_creation) {
  if (H5Pset_attr_phase_change(object_creation, compact_limit, compact_limit - 1) < 0)
    throw std::runtime_error("HDF5: cannot keep attributes compact");
}

Handle group_creation_properties() {
  Handle properties(H5Pcreate(H5P_GROUP_CREATE), H5Pclose);
  if (!properties.valid()) throw std::runtime_error("HDF5: cannot make group properties");
  keep_links_compact(properties.get());
  keep_attributes_compact(properties.get());
  return properties;
}

// Creates every missing group above `path` (not `path` itself).
void create_parent_groups(hid_t file, const std::string& label, const std::string& path) {
  const Handle properties = group_creation_properties();
  for (size_t slash = path.find('/', 1); slash != std::string::npos;
       slash = path.find('/', slash + 1)) {
    const std::string parent = path.substr(0, slash);
    if (link_exists(file, parent)) continue;
    Handle group(H5Gcreate2(file, parent.c_str(), H5P_DEFAULT, properties.get(), H5P_DEFAULT),
                 H5Gclose);
    if (!group.valid()) raise_hdf5(label, "group " + parent, "cannot create");
  }
}

// Creates (replacing) a dataset of the given shape and writes `data` into it.
void write_dataset(hid_t file, const std::string& label, const std::string& path, hid_t stored,
                   hid_t memory, const std::vector<hsize_t>& dims, const void* data) {
  check_absolute(label, path);
  const std::string object = "dataset " + path;
  if (path == "/") raise(label, object, "the root group cannot be a dataset");
  if (link_exists(file, path) && H5Ldelete(file, path.c_str(), H5P_DEFAULT) < 0)
    raise_hdf5(label, object, "cannot replace the existing object");
  create_parent_groups(file, label, path);
  Handle properties(H5Pcreate(H5P_DATASET_CREATE), H5Pclose);
  if (!properties.valid()) raise_hdf5(label, object, "cannot set up dataset creation");
  keep_attributes_compact(properties.get());
  Handle space(dims.empty() ? H5Screate(H5S_SCALAR)
                            : H5Screate_simple(static_cast<int>(dims.size()), dims.data(), nullptr),
               H5Sclose);
  if (!space.valid())
    raise_hdf5(label, object, "cannot make a dataspace of shape " + shape_text(dims));
  Handle dataset(H5Dcreate2(file, path.c_str(), stored, space.get(), H5P_DEFAULT, properties.get(),
                            H5P_DEFAULT),
                 H5Dclose);
  if (!dataset.valid()) raise_hdf5(label, object, "cannot create");
  size_t count = 1;
  for (hsize_t d : dims) count *= static_cast<size_t>(d);
  // An empty selection needs no transfer (and HDF5 rejects a null buffer for it).
  if (count > 0 && H5Dwrite(dataset.get(), memory, H5S_ALL, H5S_ALL, H5P_DEFAULT, data) < 0)
    raise_hdf5(label, object, "cannot write");
}

void read_dataset(const OpenDataset& d, hid_t memory, void* data, const std::string& label,
                  const std::string& path) {
  if (d.count() > 0 && H5Dread(d.dataset.get(), memory, H5S_ALL, H5S_ALL, H5P_DEFAULT, data) < 0)
    raise_hdf5(label, "dataset " + path, "cannot read");
}

// Reads `count` strings from a dataset or attribute whose stored type is `stored`; `read`
// performs the transfer for a given memory type into a buffer.
template <class Read>
std::vector<std::string> read_text(hid_t stored, hid_t space, size_t count, const Read& read,
                                   const std::string& label, const std::string& object) {
  if (H5Tget_class(stored) != H5T_STRING)
    raise(label, object, "holds " + describe_type(stored) + ", expected text");
  const htri_t variable = H5Tis_variable_str(stored);
  if (variable < 0) raise_hdf5(label, object, "cannot read its string type");
  std::vector<std::string> texts(count);
  if (count == 0) return texts;
  if (variable) {
    // As h5py and many other tools write text. The memory type is the stored one because HDF5
    // does not convert between character sets (ASCII and UTF-8).
    Handle memory(H5Tcopy(stored), H5Tclose);
    std::vector<char*> pointers(count, nullptr);
    if (read(memory.get(), pointers.data()) < 0) raise_hdf5(label, object, "cannot read");
    for (size_t i = 0; i < count; ++i)
      if (pointers[i]) texts[i] = pointers[i];
    H5Dvlen_reclaim(memory.get(), space, H5P_DEFAULT, pointers.data());
  } else {
    // Fixed-length strings: padded with NULs (as written here) or with spaces (Fortran style).
    const size_t width = H5Tget_size(stored);
    Handle memory(H5Tcopy(stored), H5Tclose);
    std::vector<char> buffer(count * width);
    if (!memory.valid() || read(memory.get(), buffer.data()) < 0)
      raise_hdf5(label, object, "cannot read");
    const bool space_padded = H5Tget_strpad(stored) == H5T_STR_SPACEPAD;
    for (size_t i = 0; i < count; ++i) {
      std::string text(buffer.data() + i * width, width);
      text.resize(std::min(text.find('\0'), text.size()));
      if (space_padded) text.erase(text.find_last_not_of(' ') + 1);
      texts[i] = std::move(text);
    }
  }
  return texts;
}

// Fixed-length, NUL-padded UTF-8 strings of `width` bytes (at least 1, as HDF5 requires).
// Written text is fixed-length on purpose: it lives inside the checksummed object header or in
// raw data whose extent the header fixes, whereas variable-length strings point into the global
// heap, which has no checksum, and HDF5 trusts a damaged heap's lengths when reading.
Handle fixed_string_type(size_t width) {
  Handle type(H5Tcopy(H5T_C_S1), H5Tclose);
  if (!type.valid() || H5Tset_size(type.get(), std::max<size_t>(width, 1)) < 0 ||
      H5Tset_strpad(type.get(), H5T_STR_NULLPAD) < 0 || H5Tset_cset(type.get(), H5T_CSET_UTF8) < 0)
    throw std::runtime_error("HDF5: cannot make a string type of " + std::to_string(width) +
                             " bytes");
  return type;
}

// The texts laid out as fixed-length strings of their largest length, NUL-padded.
std::vector<char> pad_texts(const std::vector<std::string_view>& texts, size_t& width) {
  width = 1;
  for (std::string_view text : texts) width = std::max(width, text.size());
  std::vector<char> buffer(texts.size() * width, '\0');
  for (size_t i = 0; i < texts.size(); ++i)
    std::copy(texts[i].begin(), texts[i].end(),
              buffer.begin() + static_cast<std::ptrdiff_t>(i * width));
  return buffer;
}

void check_no_nul(const std::string& label, const std::string& object, std::string_view text) {
  if (text.find('\0') != std::string_view::npos)
    raise(label, object, "text contains a NUL character, which HDF5 strings cannot hold");
}

std::string attribute_object(const std::string& object, const std::string& name) {
  return "attribute " + name + " of " + object;
}

// Bob Jenkins' lookup3 hashlittle(), the checksum of HDF5 metadata (H5_checksum_lookup3, which
// the library does not export).
uint32_t lookup3(const unsigned char* k, size_t length, uint32_t initval) {
  const auto rot = [](uint32_t x, int bits) { return (x << bits) | (x >> (32 - bits)); };
  const auto word = [](const unsigned char* p) {
    return uint32_t{p[0]} | uint32_t{p[1]} << 8 | uint32_t{p[2]} << 16 | uint32_t{p[3]} << 24;
  };
  uint32_t a, b, c;
  a = b = c = 0xdeadbeef + static_cast<uint32_t>(length) + initval;
  while (length > 12) {
    a += word(k);
    b += word(k + 4);
    c += word(k + 8);
    a -= c, a ^= rot(c, 4), c += b;
    b -= a, b ^= rot(a, 6), a += c;
    c -= b, c ^= rot(b, 8), b += a;
    a -= c, a ^= rot(c, 16), c += b;
    b -= a, b ^= rot(a, 19), a += c;
    c -= b, c ^= rot(b, 4), b += a;
    length -= 12;
    k += 12;
  }
  if (length == 0) return c;
  unsigned char tail[12] = {};
  std::copy(k, k + length, tail);  // the missing bytes count as zero, as in hashlittle()
  a += word(tail);
  b += word(tail + 4);
  c += word(tail + 8);
  c ^= b, c -= rot(b, 14);
  a ^= c, a -= rot(c, 11);
  b ^= a, b -= rot(a, 25);
  c ^= b, c -= rot(b, 16);
  a ^= c, a -= rot(c, 4);
  b ^= a, b -= rot(a, 14);
  c ^= b, c -= rot(b, 24);
  return c;
}

// HDF5 1.10's H5Fget_file_image() clears the "open for writing" flag in the image's superblock
// (version 2 or 3) but keeps the checksum computed with the flag set, so the image it returns
// cannot be opened. Recomputes that checksum; a no-op where it is right already.
void fix_superblock_checksum(std::vector<char>& image) {
  static constexpr unsigned char signature[8] = {0x89, 'H', 'D', 'F', '\r', '\n', 0x1a, '\n'};
  if (image.size() < 12 ||
      !std::equal(signature, signature + 8, image.begin(),
                  [](unsigned char s, char c) { return s == static_cast<unsigned char>(c); }))
    return;
  const unsigned version = static_cast<unsigned char>(image[8]);
  const size_t offset_size = static_cast<unsigned char>(image[9]);
  // Signature, version, sizes of offsets and lengths, flags; four addresses; the checksum.
  const size_t checksummed = 12 + 4 * offset_size;
  if ((version != 2 && version != 3) || image.size() < checksummed + 4) return;
  const uint32_t sum =
      lookup3(reinterpret_cast<const unsigned char*>(image.data()), checksummed, 0);
  for (int b = 0; b < 4; ++b) image[checksummed + b] = static_cast<char>(sum >> (8 * b));
}

}  // namespace

// --- Opening and closing ---------------------------------------------------------------------

File File::create(const std::string& path, const std::string& label) {
  silence_automatic_error_printing();
  const std::string shown = label.empty() ? path : label;
  // The target is opened now, so that a missing or unwritable folder fails before any work.
  const int descriptor = ::open(path.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0666);
  if (descriptor < 0)
    raise(shown, "", std::string("cannot create the file (") + std::strerror(errno) + ")");
  try {
    // The 1.8 file format and later checksum every piece of metadata (superblock, object
    // headers, B-trees, heaps' headers), so a damaged file is refused with a checksum error
    // instead of being parsed; HDF5 1.8 and later (and h5py) read it.
    Handle access(H5Pcreate(H5P_FILE_ACCESS), H5Pclose);
    if (!access.valid() || H5Pset_libver_bounds(access.get(), H5F_LIBVER_V18, H5F_LIBVER_V110) < 0)
      raise_hdf5(shown, "", "cannot set up file access");
    // In memory only (no backing store): HDF5 never writes to disk, close() does. A write error
    // inside HDF5 leaves a file it can neither close nor forget, and it crashes on it at exit.
    constexpr size_t growth = size_t{4} << 20;
    if (H5Pset_fapl_core(access.get(), growth, 0) < 0)
      raise_hdf5(shown, "", "cannot set up an in-memory file");
    Handle creation(H5Pcreate(H5P_FILE_CREATE), H5Pclose);
    if (!creation.valid()) raise_hdf5(shown, "", "cannot set up file creation");
    keep_links_compact(creation.get());  // of the root group
    keep_attributes_compact(creation.get());
    const hid_t id = H5Fcreate(path.c_str(), H5F_ACC_TRUNC, creation.get(), access.get());
    if (id < 0) raise_hdf5(shown, "", "cannot create the file");
    return File(id, shown, descriptor);
  } catch (...) {
    ::close(descriptor);
    throw;
  }
}

File File::open(const std::string& path, unsigned flags) {
  silence_automatic_error_printing();
  struct stat info {};
  if (stat(path.c_str(), &info) != 0)
    raise(path, "", std::string("cannot open: ") + std::strerror(errno));
  if (!S_ISREG(info.st_mode)) raise(path, "", "cannot open: not a regular file");
  const htri_t is_hdf5 = H5Fis_hdf5(path.c_str());
  if (is_hdf5 == 0) raise(path, "", "not an HDF5 file (no HDF5 signature)");
  if (is_hdf5 < 0) raise_hdf5(path, "", "cannot open as HDF5");
  const hid_t id = H5Fopen(path.c_str(), flags, H5P_DEFAULT);
  if (id < 0) raise_hdf5(path, "", "cannot open as HDF5 (the file is damaged or truncated)");
  return File(id, path);
}

File File::open_read_only(const std::string& path) {
  return open(path, H5F_ACC_RDONLY);
}
File File::open_read_write(const std::string& path) {
  return open(path, H5F_ACC_RDWR);
}

File::~File() {
  try {
    close();
  } catch (const std::exception&) {
    // Quietly, as documented: the caller who wants to know calls close().
  }
  release();
}

File::File(File&& other) noexcept
    : id_(std::exchange(other.id_, -1)),
      descriptor_(std::exchange(other.descriptor_, -1)),
      label_(std::move(other.label_)) {}

File& File::operator=(File&& other) noexcept {
  if (this != &other) {
    try {
      close();
    } catch (const std::exception&) {
    }
    release();
    id_ = std::exchange(other.id_, -1);
    descriptor_ = std::exchange(other.descriptor_, -1);
    label_ = std::move(other.label_);
  }
  return *this;
}

void File::release() noexcept {
  if (id_ >= 0) H5Fclose(std::exchange(id_, -1));
  if (descriptor_ >= 0) ::close(std::exchange(descriptor_, -1));
}

void File::close() {
  if (id_ < 0) return;
  if (descriptor_ < 0) {
    const herr_t status = H5Fclose(std::exchange(id_, -1));
    if (status < 0) raise_hdf5(label_, "", "cannot close the file (data may not be on disk)");
    return;
  }
  // A created file: its image leaves memory only here. Whatever happens, HDF5's in-memory
  // file and the descriptor are closed before this returns.
  struct Release {
    File& file;
    ~Release() { file.release(); }
  } release_on_exit{*this};
  if (H5Fflush(id_, H5F_SCOPE_GLOBAL) < 0) raise_hdf5(label_, "", "cannot finish the file");
  const ssize_t size = H5Fget_file_image(id_, nullptr, 0);
  if (size < 0) raise_hdf5(label_, "", "cannot finish the file");
  std::vector<char> image(static_cast<size_t>(size));
  if (size > 0 && H5Fget_file_image(id_, image.data(), image.size()) != size)
    raise_hdf5(label_, "", "cannot finish the file");
  fix_superblock_checksum(image);
  const char* data = image.data();
  size_t left = image.size();
  while (left > 0) {
    const ssize_t written = ::write(descriptor_, data, left);
    if (written < 0 && errno == EINTR) continue;
    if (written < 0)
      raise(label_, "", std::string("cannot write the file (") + std::strerror(errno) + ")");
    data += written;
    left -= static_cast<size_t>(written);
  }
  // close() is where some file systems (NFS) report write errors.
  if (::close(std::exchange(descriptor_, -1)) != 0)
    raise(label_, "", std::string("cannot write the file (") + std::strerror(errno) + ")");
}

// --- Groups ------------------------------------------------------------------------------------

void File::create_group(const std::string& path) {
  check_absolute(label_, path);
  if (link_exists(id_, path)) return;
  create_parent_groups(id_, label_, path);
  const Handle properties = group_creation_properties();
  Handle group(H5Gcreate2(id_, path.c_str(), H5P_DEFAULT, properties.get(), H5P_DEFAULT), H5Gclose);
  if (!group.valid()) raise_hdf5(label_, "group " + path, "cannot create");
}

bool File::exists(const std::string& path) const {
  check_absolute(label_, path);
  return link_exists(id_, path);
}

std::vector<std::string> File::children(const std::string& group_path) const {
  check_absolute(label_, group_path);
  const std::string object = "group " + group_path;
  if (!link_exists(id_, group_path)) raise(label_, object, "missing");
  Handle group(H5Gopen2(id_, group_path.c_str(), H5P_DEFAULT), H5Gclose);
  if (!group.valid()) raise_hdf5(label_, object, "cannot open as a group");
  H5G_info_t info;
  if (H5Gget_info(group.get(), &info) < 0) raise_hdf5(label_, object, "cannot list");
  std::vector<std::string> names;
  for (hsize_t i = 0; i < info.nlinks; ++i) {
    const ssize_t length = H5Lget_name_by_idx(group.get(), ".", H5_INDEX_NAME, H5_ITER_INC, i,
                                              nullptr, 0, H5P_DEFAULT);
    if (length < 0) raise_hdf5(label_, object, "cannot list");
    std::string name(static_cast<size_t>(length) + 1, '\0');
    if (H5Lget_name_by_idx(group.get(), ".", H5_INDEX_NAME, H5_ITER_INC, i, name.data(),
                           name.size(), H5P_DEFAULT) < 0)
      raise_hdf5(label_, object, "cannot list");
    name.resize(static_cast<size_t>(length));
    names.push_back(std::move(name));
  }
  return names;
}

// --- Numeric datasets --------------------------------------------------------------------------

template <class T>
void File::write_vector(const std::string& path, const std::vector<T>& values) {
  write_dataset(id_, label_, path, Element<T>::stored(), Element<T>::memory(),
                {static_cast<hsize_t>(values.size())}, values.data());
}

template <class T>
std::vector<T> File::read_vector(const std::string& path,
                                 std::optional<size_t> expected_size) const {
  const OpenDataset d = open_dataset(id_, label_, path);
  require_shape(label_, path, d.dims, 1, expected_size, std::nullopt,
                expected_rows_text(expected_size, ""));
  check_element_type<T>(d.type.get(), label_, "dataset " + path);
  std::vector<T> values(d.count());
  read_dataset(d, Element<T>::memory(), values.data(), label_, path);
  return values;
}

template void File::write_vector(const std::string&, const std::vector<double>&);
template void File::write_vector(const std::string&, const std::vector<int32_t>&);
template void File::write_vector(const std::string&, const std::vector<uint32_t>&);
template void File::write_vector(const std::string&, const std::vector<uint64_t>&);
template void File::write_vector(const std::string&, const std::vector<uint8_t>&);
template std::vector<double> File::read_vector(const std::string&, std::optional<size_t>) const;
template std::vector<int32_t> File::read_vector(const std::string&, std::optional<size_t>) const;
template std::vector<uint32_t> File::read_vector(const std::string&, std::optional<size_t>) const;
template std::vector<uint64_t> File::read_vector(const std::string&, std::optional<size_t>) const;
template std::vector<uint8_t> File::read_vector(const std::string&, std::optional<size_t>) const;

void File::write_vec3s(const std::string& path, const std::vector<Vec3>& rows) {
  std::vector<double> flat;
  flat.reserve(3 * rows.size());
  for (const Vec3& row : rows) flat.insert(flat.end(), {row.x(), row.y(), row.z()});
  write_dataset(id_, label_, path, Element<double>::stored(), Element<double>::memory(),
                {static_cast<hsize_t>(rows.size()), 3}, flat.data());
}

std::vector<Vec3> File::read_vec3s(const std::string& path,
                                   std::optional<size_t> expected_rows) const {
  const OpenDataset d = open_dataset(id_, label_, path);
  require_shape(label_, path, d.dims, 2, expected_rows, 3, expected_rows_text(expected_rows, ",3"));
  check_element_type<double>(d.type.get(), label_, "dataset " + path);
  std::vector<double> flat(d.count());
  read_dataset(d, Element<double>::memory(), flat.data(), label_, path);
  std::vector<Vec3> rows(d.dims[0]);
  for (size_t r = 0; r < rows.size(); ++r)
    rows[r] = Vec3(flat[3 * r], flat[3 * r + 1], flat[3 * r + 2]);
  return rows;
}

void File::write_images(const std::string& path, const std::vector<Image>& rows) {
  std::vector<int32_t> flat;
  flat.reserve(3 * rows.size());
  for (const Image& row : rows) flat.insert(flat.end(), {row.x(), row.y(), row.z()});
  write_dataset(id_, label_, path, Element<int32_t>::stored(), Element<int32_t>::memory(),
                {static_cast<hsize_t>(rows.size()), 3}, flat.data());
}

std::vector<Image> File::read_images(const std::string& path,
                                     std::optional<size_t> expected_rows) const {
  const OpenDataset d = open_dataset(id_, label_, path);
  require_shape(label_, path, d.dims, 2, expected_rows, 3, expected_rows_text(expected_rows, ",3"));
  check_element_type<int32_t>(d.type.get(), label_, "dataset " + path);
  std::vector<int32_t> flat(d.count());
  read_dataset(d, Element<int32_t>::memory(), flat.data(), label_, path);
  std::vector<Image> rows(d.dims[0]);
  for (size_t r = 0; r < rows.size(); ++r)
    rows[r] = Image(flat[3 * r], flat[3 * r + 1], flat[3 * r + 2]);
  return rows;
}

void File::write_matrix(const std::string& path, const DoubleMatrix& matrix) {
  if (matrix.values.size() != matrix.rows * matrix.cols)
    raise(label_, "dataset " + path,
          "matrix of " + std::to_string(matrix.rows) + " x " + std::to_string(matrix.cols) +
              " has " + std::to_string(matrix.values.size()) + " values");
  write_dataset(id_, label_, path, Element<double>::stored(), Element<double>::memory(),
                {static_cast<hsize_t>(matrix.rows), static_cast<hsize_t>(matrix.cols)},
                matrix.values.data());
}

DoubleMatrix File::read_matrix(const std::string& path) const {
  const OpenDataset d = open_dataset(id_, label_, path);
  require_shape(label_, path, d.dims, 2, std::nullopt, std::nullopt, "[rows,columns]");
  check_element_type<double>(d.type.get(), label_, "dataset " + path);
  DoubleMatrix matrix{static_cast<size_t>(d.dims[0]), static_cast<size_t>(d.dims[1]),
                      std::vector<double>(d.count())};
  read_dataset(d, Element<double>::memory(), matrix.values.data(), label_, path);
  return matrix;
}

// --- Text datasets -----------------------------------------------------------------------------

void File::write_string(const std::string& path, std::string_view text) {
  check_no_nul(label_, "dataset " + path, text);
  size_t width = 0;
  const std::vector<char> buffer = pad_texts({text}, width);
  const Handle type = fixed_string_type(width);
  write_dataset(id_, label_, path, type.get(), type.get(), {}, buffer.data());
}

std::string File::read_string(const std::string& path) const {
  const OpenDataset d = open_dataset(id_, label_, path);
  if (!(d.dims.empty() || (d.dims.size() == 1 && d.dims[0] == 1)))
    raise(label_, "dataset " + path, "has shape " + shape_text(d.dims) + ", expected one text");
  const auto read = [&](hid_t memory, void* buffer) {
    return H5Dread(d.dataset.get(), memory, H5S_ALL, H5S_ALL, H5P_DEFAULT, buffer);
  };
  return read_text(d.type.get(), d.space.get(), 1, read, label_, "dataset " + path).front();
}

void File::write_strings(const std::string& path, const std::vector<std::string>& texts) {
  for (const std::string& text : texts) check_no_nul(label_, "dataset " + path, text);
  size_t width = 0;
  const std::vector<char> buffer =
      pad_texts(std::vector<std::string_view>(texts.begin(), texts.end()), width);
  const Handle type = fixed_string_type(width);
  write_dataset(id_, label_, path, type.get(), type.get(), {static_cast<hsize_t>(texts.size())},
                buffer.data());
}

std::vector<std::string> File::read_strings(const std::string& path) const {
  const OpenDataset d = open_dataset(id_, label_, path);
  require_shape(label_, path, d.dims, 1, std::nullopt, std::nullopt, "[N]");
  const auto read = [&](hid_t memory, void* buffer) {
    return H5Dread(d.dataset.get(), memory, H5S_ALL, H5S_ALL, H5P_DEFAULT, buffer);
  };
  return read_text(d.type.get(), d.space.get(), d.count(), read, label_, "dataset " + path);
}

// --- Attributes --------------------------------------------------------------------------------

namespace {

// Writes a scalar attribute, replacing one of the same name.
void write_attribute(hid_t file, const std::string& label, const std::string& object,
                     const std::string& name, hid_t stored, hid_t memory, const void* value) {
  check_absolute(label, object);
  const std::string where = attribute_object(object, name);
  if (!link_exists(file, object)) raise(label, where, "its object " + object + " is missing");
  const htri_t present = H5Aexists_by_name(file, object.c_str(), name.c_str(), H5P_DEFAULT);
  if (present < 0) raise_hdf5(label, where, "cannot read");
  if (present > 0 && H5Adelete_by_name(file, object.c_str(), name.c_str(), H5P_DEFAULT) < 0)
    raise_hdf5(label, where, "cannot replace");
  Handle space(H5Screate(H5S_SCALAR), H5Sclose);
  Handle attribute(H5Acreate_by_name(file, object.c_str(), name.c_str(), stored, space.get(),
                                     H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT),
                   H5Aclose);
  if (!space.valid() || !attribute.valid()) raise_hdf5(label, where, "cannot create");
  if (H5Awrite(attribute.get(), memory, value) < 0) raise_hdf5(label, where, "cannot write");
}

struct OpenAttribute {
  Handle attribute, space, type;
};

OpenAttribute open_attribute(hid_t file, const std::string& label, const std::string& object,
                             const std::string& name) {
  check_absolute(label, object);
  const std::string where = attribute_object(object, name);
  if (!link_exists(file, object)) raise(label, where, "missing (no object " + object + ")");
  const htri_t present = H5Aexists_by_name(file, object.c_str(), name.c_str(), H5P_DEFAULT);
  if (present < 0) raise_hdf5(label, where, "cannot read");
  if (present == 0) raise(label, where, "missing");
  Handle attribute(H5Aopen_by_name(file, object.c_str(), name.c_str(), H5P_DEFAULT, H5P_DEFAULT),
                   H5Aclose);
  if (!attribute.valid()) raise_hdf5(label, where, "cannot open");
  Handle space(H5Aget_space(attribute.get()), H5Sclose);
  Handle type(H5Aget_type(attribute.get()), H5Tclose);
  if (!space.valid() || !type.valid()) raise_hdf5(label, where, "cannot read its shape or type");
  const hssize_t points = H5Sget_simple_extent_npoints(space.get());
  if (points != 1)
    raise(label, where, "holds " + std::to_string(points) + " values, expected a single one");
  return {std::move(attribute), std::move(space), std::move(type)};
}

template <class T>
T read_scalar_attribute(hid_t file, const std::string& label, const std::string& object,
                        const std::string& name) {
  const OpenAttribute a = open_attribute(file, label, object, name);
  const std::string where = attribute_object(object, name);
  check_element_type<T>(a.type.get(), label, where);
  T value{};
  if (H5Aread(a.attribute.get(), Element<T>::memory(), &value) < 0)
    raise_hdf5(label, where, "cannot read");
  return value;
}

}  // namespace

bool File::has_attribute(const std::string& object, const std::string& name) const {
  check_absolute(label_, object);
  return link_exists(id_, object) &&
         H5Aexists_by_name(id_, object.c_str(), name.c_str(), H5P_DEFAULT) > 0;
}

void File::set_string_attribute(const std::string& object, const std::string& name,
                                std::string_view value) {
  check_no_nul(label_, attribute_object(object, name), value);
  size_t width = 0;
  const std::vector<char> buffer = pad_texts({value}, width);
  const Handle type = fixed_string_type(width);
  write_attribute(id_, label_, object, name, type.get(), type.get(), buffer.data());
}

void File::set_double_attribute(const std::string& object, const std::string& name, double value) {
  write_attribute(id_, label_, object, name, Element<double>::stored(), Element<double>::memory(),
                  &value);
}

void File::set_int64_attribute(const std::string& object, const std::string& name, int64_t value) {
  write_attribute(id_, label_, object, name, Element<int64_t>::stored(), Element<int64_t>::memory(),
                  &value);
}

void File::set_uint64_attribute(const std::string& object, const std::string& name,
                                uint64_t value) {
  write_attribute(id_, label_, object, name, Element<uint64_t>::stored(),
                  Element<uint64_t>::memory(), &value);
}

std::string File::string_attribute(const std::string& object, const std::string& name) const {
  const OpenAttribute a = open_attribute(id_, label_, object, name);
  const auto read = [&](hid_t memory, void* buffer) {
    return H5Aread(a.attribute.get(), memory, buffer);
  };
  return read_text(a.type.get(), a.space.get(), 1, read, label_, attribute_object(object, name))
      .front();
}

double File::double_attribute(const std::string& object, const std::string& name) const {
  return read_scalar_attribute<double>(id_, label_, object, name);
}

int64_t File::int64_attribute(const std::string& object, const std::string& name) const {
  return read_scalar_attribute<int64_t>(id_, label_, object, name);
}

uint64_t File::uint64_attribute(const std::string& object, const std::string& name) const {
  return read_scalar_attribute<uint64_t>(id_, label_, object, name);
}

}  // namespace dem::pipeline::hdf5
