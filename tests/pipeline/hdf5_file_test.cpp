#include "dem/pipeline/formats/hdf5_file.hpp"

#include <gtest/gtest.h>
#include <hdf5.h>

#include <bit>
#include <cmath>
#include <fstream>
#include <limits>
#include <stdexcept>
#include <string>
#include <vector>

#include "scenes.hpp"

namespace dem::pipeline::hdf5 {
namespace {

using test::ScratchDir;

// Runs `action`, expects a std::runtime_error, and returns its message.
template <class Action>
std::string error_of(const Action& action) {
  try {
    action();
  } catch (const std::runtime_error& e) {
    return e.what();
  }
  ADD_FAILURE() << "no std::runtime_error was thrown";
  return "";
}

TEST(Hdf5File, RoundTripsNumericDatasetsBitExactly) {
  ScratchDir dir;
  const std::string path = dir.file("numbers.h5");
  const std::vector<double> doubles = {0.1,
                                       -0.0,
                                       std::numeric_limits<double>::denorm_min(),
                                       std::numeric_limits<double>::infinity(),
                                       std::numeric_limits<double>::quiet_NaN(),
                                       1e308};
  const std::vector<int32_t> int32s = {std::numeric_limits<int32_t>::min(), -1, 0, 7};
  const std::vector<uint32_t> uint32s = {0, std::numeric_limits<uint32_t>::max()};
  const std::vector<uint64_t> uint64s = {0, 1, std::numeric_limits<uint64_t>::max()};
  const std::vector<uint8_t> uint8s = {0, 1, 255};
  const std::vector<Vec3> vectors = {Vec3(1, 2, 3), Vec3(-0.5, 1e-300, 4)};
  const std::vector<Image> images = {Image(-1, 0, 1), Image(2, -3, 0)};
  const DoubleMatrix matrix{2, 3, {1, 2, 3, 4, 5, 6}};
  {
    File f = File::create(path);
    f.write_vector("/a/doubles", doubles);
    f.write_vector("/a/int32s", int32s);
    f.write_vector("/a/uint32s", uint32s);
    f.write_vector("/b/c/uint64s", uint64s);
    f.write_vector("/uint8s", uint8s);
    f.write_vector("/empty", std::vector<double>{});
    f.write_vec3s("/vectors", vectors);
    f.write_vec3s("/no_vectors", {});
    f.write_images("/images", images);
    f.write_matrix("/matrix", matrix);
    f.close();
  }
  const File f = File::open_read_only(path);
  const std::vector<double> d = f.read_vector<double>("/a/doubles", doubles.size());
  ASSERT_EQ(d.size(), doubles.size());
  for (size_t i = 0; i < d.size(); ++i)
    EXPECT_EQ(std::bit_cast<uint64_t>(d[i]), std::bit_cast<uint64_t>(doubles[i])) << i;
  EXPECT_EQ(f.read_vector<int32_t>("/a/int32s"), int32s);
  EXPECT_EQ(f.read_vector<uint32_t>("/a/uint32s"), uint32s);
  EXPECT_EQ(f.read_vector<uint64_t>("/b/c/uint64s"), uint64s);
  EXPECT_EQ(f.read_vector<uint8_t>("/uint8s"), uint8s);
  EXPECT_TRUE(f.read_vector<double>("/empty").empty());
  EXPECT_EQ(f.read_vec3s("/vectors", 2), vectors);
  EXPECT_TRUE(f.read_vec3s("/no_vectors").empty());
  EXPECT_EQ(f.read_images("/images"), images);
  const DoubleMatrix m = f.read_matrix("/matrix");
  EXPECT_EQ(m.rows, 2u);
  EXPECT_EQ(m.cols, 3u);
  EXPECT_EQ(m.values, matrix.values);
}

TEST(Hdf5File, RoundTripsTextAndAttributes) {
  ScratchDir dir;
  const std::string path = dir.file("text.h5");
  const std::vector<std::string> texts = {"{\"stage\":\"specimen\"}", "", "Grad \u00b0 \u03c4"};
  {
    File f = File::create(path);
    f.write_string("/model", "{\"law\":\"linear\"}");
    f.write_string("/blank", "");
    f.write_strings("/events", texts);
    f.write_strings("/no_events", {});
    f.create_group("/meta");
    f.set_string_attribute("/meta", "name", "quick");
    f.set_double_attribute("/meta", "time", 0.1);
    f.set_int64_attribute("/meta", "version", -3);
    f.set_uint64_attribute("/meta", "step", std::numeric_limits<uint64_t>::max());
    f.set_int64_attribute("/meta", "version", 4);  // replaces
    f.set_string_attribute("/model", "on_a_dataset", "yes");
    f.close();
  }
  const File f = File::open_read_only(path);
  EXPECT_EQ(f.read_string("/model"), "{\"law\":\"linear\"}");
  EXPECT_EQ(f.read_string("/blank"), "");
  EXPECT_EQ(f.read_strings("/events"), texts);
  EXPECT_TRUE(f.read_strings("/no_events").empty());
  EXPECT_EQ(f.string_attribute("/meta", "name"), "quick");
  EXPECT_EQ(f.double_attribute("/meta", "time"), 0.1);
  EXPECT_EQ(f.int64_attribute("/meta", "version"), 4);
  EXPECT_EQ(f.uint64_attribute("/meta", "step"), std::numeric_limits<uint64_t>::max());
  EXPECT_EQ(f.string_attribute("/model", "on_a_dataset"), "yes");
  EXPECT_TRUE(f.has_attribute("/meta", "name"));
  EXPECT_FALSE(f.has_attribute("/meta", "nothing"));
  EXPECT_FALSE(f.has_attribute("/nowhere", "name"));
}

// h5py and many other tools write text as variable-length strings; those files must read too.
TEST(Hdf5File, ReadsVariableLengthTextOfOtherTools) {
  ScratchDir dir;
  const std::string path = dir.file("h5py_style.h5");
  {
    const hid_t file = H5Fcreate(path.c_str(), H5F_ACC_TRUNC, H5P_DEFAULT, H5P_DEFAULT);
    const hid_t type = H5Tcopy(H5T_C_S1);
    H5Tset_size(type, H5T_VARIABLE);
    const hsize_t two = 2;
    const hid_t list_space = H5Screate_simple(1, &two, nullptr);
    const char* events[] = {"{\"stage\":\"a\"}", "{}"};
    const hid_t list =
        H5Dcreate2(file, "/events", type, list_space, H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT);
    H5Dwrite(list, type, H5S_ALL, H5S_ALL, H5P_DEFAULT, events);
    const hid_t scalar = H5Screate(H5S_SCALAR);
    const char* name = "quick";
    const hid_t attribute = H5Acreate2(file, "name", type, scalar, H5P_DEFAULT, H5P_DEFAULT);
    H5Awrite(attribute, type, &name);
    H5Aclose(attribute);
    H5Dclose(list);
    for (hid_t id : {scalar, list_space}) H5Sclose(id);
    H5Tclose(type);
    H5Fclose(file);
  }
  const File f = File::open_read_only(path);
  EXPECT_EQ(f.read_strings("/events"), (std::vector<std::string>{"{\"stage\":\"a\"}", "{}"}));
  EXPECT_EQ(f.string_attribute("/", "name"), "quick");
}

// Dense storage (a fractal heap without checksums) is what HDF5 crashes on when damaged; links
// and attributes must stay in the checksummed object headers however many there are.
TEST(Hdf5File, ManyLinksAndAttributesStayInTheObjectHeaders) {
  ScratchDir dir;
  const std::string path = dir.file("many.h5");
  {
    File f = File::create(path);
    for (int k = 0; k < 40; ++k) {
      // (Built with append: GCC 12 warns falsely on "literal" + std::to_string.)
      const std::string index = std::to_string(k);
      f.write_vector(std::string("/").append(index), std::vector<double>{1.0});
      f.write_vector(std::string("/group/").append(index), std::vector<double>{1.0});
      f.set_double_attribute("/group", std::string("a").append(index), k);
      f.set_double_attribute("/0", std::string("a").append(index), k);
    }
    f.close();
  }
  const hid_t file = H5Fopen(path.c_str(), H5F_ACC_RDONLY, H5P_DEFAULT);
  for (const char* group_path : {"/", "/group"}) {
    H5G_info_t info;
    ASSERT_GE(H5Gget_info_by_name(file, group_path, &info, H5P_DEFAULT), 0);
    EXPECT_EQ(info.storage_type, H5G_STORAGE_TYPE_COMPACT) << group_path;
    EXPECT_EQ(info.nlinks, group_path[1] ? 40u : 41u);
  }
  for (const char* object_path : {"/group", "/0"}) {
    H5O_info_t info;
    ASSERT_GE(H5Oget_info_by_name(file, object_path, &info, H5P_DEFAULT), 0);
    EXPECT_EQ(info.num_attrs, 40u);
    EXPECT_EQ(info.meta_size.attr.heap_size, 0u) << object_path << ": attributes in a heap";
  }
  H5Fclose(file);
}

TEST(Hdf5File, WritingReplacesAnExistingDataset) {
  ScratchDir dir;
  const std::string path = dir.file("replace.h5");
  File f = File::create(path);
  f.write_vector("/x", std::vector<double>{1, 2, 3});
  f.write_vector("/x", std::vector<int32_t>{4, 5});
  EXPECT_EQ(f.read_vector<int32_t>("/x"), (std::vector<int32_t>{4, 5}));
}

TEST(Hdf5File, ListsChildrenInNameOrder) {
  ScratchDir dir;
  File f = File::create(dir.file("children.h5"));
  f.write_vector("/g/b", std::vector<double>{1});
  f.write_vector("/g/a", std::vector<double>{1});
  f.create_group("/g/c");
  EXPECT_EQ(f.children("/g"), (std::vector<std::string>{"a", "b", "c"}));
  EXPECT_TRUE(f.exists("/g/c"));
  EXPECT_FALSE(f.exists("/g/d/e"));
  EXPECT_TRUE(f.exists("/"));
}

TEST(Hdf5File, MissingObjectsAreNamedWithTheFile) {
  ScratchDir dir;
  const std::string path = dir.file("checkpoint.h5");
  File f = File::create(path);
  f.create_group("/particles");
  EXPECT_EQ(error_of([&] { f.read_vector<double>("/particles/radius"); }),
            path + ": dataset /particles/radius: missing");
  EXPECT_EQ(error_of([&] { f.read_vec3s("/nowhere/position"); }),
            path + ": dataset /nowhere/position: missing");
  EXPECT_EQ(error_of([&] { f.double_attribute("/particles", "dt"); }),
            path + ": attribute dt of /particles: missing");
  EXPECT_EQ(error_of([&] { f.children("/walls"); }), path + ": group /walls: missing");
}

TEST(Hdf5File, WrongShapesAreNamed) {
  ScratchDir dir;
  const std::string path = dir.file("shapes.h5");
  File f = File::create(path);
  f.write_matrix("/position", DoubleMatrix{4, 2, std::vector<double>(8, 0.0)});
  f.write_vector("/radius", std::vector<double>(5, 1.0));
  EXPECT_EQ(error_of([&] { f.read_vec3s("/position"); }),
            path + ": dataset /position: has shape [4,2], expected [N,3]");
  EXPECT_EQ(error_of([&] { f.read_vec3s("/radius", 5); }),
            path + ": dataset /radius: has shape [5], expected [5,3]");
  EXPECT_EQ(error_of([&] { f.read_vector<double>("/radius", 6); }),
            path + ": dataset /radius: has shape [5], expected [6]");
  EXPECT_EQ(error_of([&] { f.read_vector<double>("/position"); }),
            path + ": dataset /position: has shape [4,2], expected [N]");
  EXPECT_EQ(error_of([&] { f.read_string("/radius"); }),
            path + ": dataset /radius: has shape [5], expected one text");
}

TEST(Hdf5File, NarrowingOrForeignElementTypesAreRefused) {
  ScratchDir dir;
  const std::string path = dir.file("types.h5");
  File f = File::create(path);
  f.write_vector("/doubles", std::vector<double>{1.5});
  f.write_vector("/uint64s", std::vector<uint64_t>{1});
  f.write_vector("/int32s", std::vector<int32_t>{-1});
  f.write_strings("/text", {"x"});
  f.create_group("/g");
  f.set_double_attribute("/g", "value", 2.0);
  EXPECT_EQ(
      error_of([&] { f.read_vector<int32_t>("/doubles"); }),
      path +
          ": dataset /doubles: holds 64-bit floats, expected signed integers of at most 32 bits");
  EXPECT_EQ(error_of([&] { f.read_vector<uint32_t>("/uint64s"); }),
            path +
                ": dataset /uint64s: holds unsigned 64-bit integers, expected unsigned integers of "
                "at most 32 bits");
  EXPECT_EQ(error_of([&] { f.read_vector<uint64_t>("/int32s"); }),
            path +
                ": dataset /int32s: holds signed 32-bit integers, expected unsigned integers of at "
                "most 64 bits");
  EXPECT_EQ(error_of([&] { f.read_vector<double>("/text"); }),
            path + ": dataset /text: holds text, expected 64-bit floats");
  EXPECT_EQ(error_of([&] { f.read_strings("/doubles"); }),
            path + ": dataset /doubles: holds 64-bit floats, expected text");
  EXPECT_EQ(error_of([&] { f.int64_attribute("/g", "value"); }),
            path +
                ": attribute value of /g: holds 64-bit floats, expected signed integers of at most "
                "64 bits");
  EXPECT_EQ(
      error_of([&] { f.read_vector<double>("/g"); }).rfind(path + ": dataset /g: cannot open", 0),
      0u);
  // A wider type from a narrower stored one is no loss.
  EXPECT_EQ(f.read_vector<uint64_t>("/uint64s"), std::vector<uint64_t>{1});
}

TEST(Hdf5File, FilesThatAreNotHdf5AreRefusedByName) {
  ScratchDir dir;
  const std::string text = dir.file("notes.h5");
  std::ofstream(text) << "this is not an HDF5 file\n";
  EXPECT_EQ(error_of([&] { File::open_read_only(text); }),
            text + ": not an HDF5 file (no HDF5 signature)");
  const std::string missing = dir.file("missing.h5");
  EXPECT_EQ(error_of([&] { File::open_read_only(missing); }),
            missing + ": cannot open: No such file or directory");
  EXPECT_EQ(error_of([&] { File::open_read_only(dir.path().string()); }),
            dir.path().string() + ": cannot open: not a regular file");
  const std::string no_folder = dir.file("no/such/folder/x.h5");
  EXPECT_EQ(
      error_of([&] { File::create(no_folder); }).rfind(no_folder + ": cannot create the file", 0),
      0u);
}

TEST(Hdf5File, ErrorsNameTheLabelRatherThanTheTemporary) {
  ScratchDir dir;
  File f = File::create(dir.file("out.h5.tmp.1"), "out.h5");
  EXPECT_EQ(f.label(), "out.h5");
  EXPECT_EQ(error_of([&] { f.read_vector<double>("/x"); }), "out.h5: dataset /x: missing");
}

TEST(Hdf5File, RelativePathsAreRefused) {
  ScratchDir dir;
  const std::string path = dir.file("paths.h5");
  File f = File::create(path);
  EXPECT_EQ(error_of([&] { f.write_vector("x", std::vector<double>{1}); }),
            path + ": x: not an absolute HDF5 path like /group/name");
}

TEST(Hdf5File, HdfPrintsNothingOnErrors) {
  ScratchDir dir;
  const std::string path = dir.file("quiet.h5");
  File::create(path).close();
  ::testing::internal::CaptureStderr();
  File f = File::open_read_only(path);
  EXPECT_THROW(f.read_vector<double>("/missing"), std::runtime_error);
  EXPECT_THROW(f.double_attribute("/", "missing"), std::runtime_error);
  EXPECT_THROW(File::create(dir.file("no/such/folder.h5")), std::runtime_error);
  EXPECT_EQ(::testing::internal::GetCapturedStderr(), "");
}

}  // namespace
}  // namespace dem::pipeline::hdf5
