#include "dem/pipeline/formats/checkpoint.hpp"

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <regex>
#include <stdexcept>
#include <string>

#include "dem/pipeline/formats/atomic_file.hpp"
#include "dem/pipeline/formats/hdf5_file.hpp"
#include "dem/pipeline/formats/state_hash.hpp"
#include "dem/pipeline/runtime/build_info.hpp"
#include "scenes.hpp"

namespace dem::pipeline {
namespace {

using test::Boundary;
using test::make_scene;
using test::ScratchDir;

CheckpointExtras sample_extras() {
  CheckpointExtras extras;
  extras.experiment = "quick";
  extras.kind = "consolidated";
  extras.controller = {{"servo", {{"gain", 0.25}, {"target_pa", 1.0e5}}}, {"phase", "hold"}};
  extras.events = {{{"stage", "specimen"}, {"output_state_hash", "abc"}},
                   {{"stage", "consolidate"}, {"steps", 1200}}};
  // More than ten tables, so that "10_" sorting before "2_" by name would show.
  for (int k = 0; k < 12; ++k)
    extras.series.push_back({"stage" + std::to_string(k),
                             {"step", "time", "p"},
                             {{1.0 * k, 0.1, 1e5}, {2.0 * k, 0.2, -0.0}}});
  extras.series.push_back({"empty", {"step"}, {}});
  extras.model = {{"normal", {{"name", "linear_spring"}, {"kn", 3.3e4}}}};
  return extras;
}

std::string error_of(const std::function<void()>& action) {
  try {
    action();
  } catch (const std::runtime_error& e) {
    return e.what();
  }
  ADD_FAILURE() << "no std::runtime_error was thrown";
  return "";
}

bool starts_with(const std::string& text, const std::string& prefix) {
  return text.rfind(prefix, 0) == 0;
}

// Runs 2n steps in one go and n + checkpoint + restore + n steps: the states must be identical
// bit for bit, with a neighbour-list rebuild on both sides of the checkpoint.
void expect_exact_restart(Boundary boundary, uint64_t n, double skin_scale = 1.0) {
  ScratchDir dir;
  const std::string path = dir.file("restart.h5");
  System uninterrupted = make_scene(boundary);
  if (skin_scale != 1.0) {
    uninterrupted.numerics.skin *= skin_scale;
    uninterrupted.rebuild();
  }
  System first_half = uninterrupted;
  uninterrupted.run(2 * n);
  first_half.run(n);
  ASSERT_GT(first_half.rebuild_count, 1u) << "no rebuild before the checkpoint: raise n";
  ASSERT_FALSE(first_half.stored_contacts().empty());

  write_checkpoint(path, first_half, sample_extras());
  LoadedCheckpoint loaded = read_checkpoint(path);
  EXPECT_EQ(loaded.state_hash, state_hash(first_half));
  EXPECT_EQ(loaded.system.rebuild_count, first_half.rebuild_count);
  loaded.system.run(n);
  EXPECT_GT(loaded.system.rebuild_count, first_half.rebuild_count)
      << "no rebuild after the restart: raise n";

  // The copy continued without a checkpoint must agree too, or the test itself is broken.
  first_half.run(n);
  ASSERT_EQ(state_hash(first_half), state_hash(uninterrupted));
  EXPECT_EQ(state_hash(loaded.system), state_hash(uninterrupted));
  EXPECT_EQ(loaded.system.step, 2 * n);
  EXPECT_EQ(loaded.system.rebuild_count, uninterrupted.rebuild_count);
  EXPECT_TRUE(loaded.system.particles.x == uninterrupted.particles.x);
  EXPECT_TRUE(loaded.system.particles.force == uninterrupted.particles.force);
}

TEST(CheckpointRestart, PeriodicCellContinuesBitExactly) {
  expect_exact_restart(Boundary::periodic, 600);
}

TEST(CheckpointRestart, LeesEdwardsShearContinuesBitExactly) {
  expect_exact_restart(Boundary::lees_edwards, 400);
}

// The walls hold the grains back, and the rebuild bound takes the walls' own motion out as
// affine: only the grains' slow motion relative to it uses the skin up, so a thinner skin.
TEST(CheckpointRestart, WallsContinueBitExactly) {
  expect_exact_restart(Boundary::walls, 2000, 0.25);
}

// A collision split by a checkpoint at each of its steps: the first step of the contact, the
// own momentum of the normal dashpot's rate prediction and the release impulse on the step
// after it (docs/design.md, "Collisions at the production step") continue bit for bit.
TEST(CheckpointRestart, ACollisionSplitAtAnyStepContinuesBitExactly) {
  ScratchDir dir;
  System s;
  s.cell.periodic = {false, false, false};
  s.cell.lengths = Vec3(1e-2, 1e-2, 1e-2);
  const double r = 9e-5, v = 0.1, gap = 3e-8;
  s.particles.add(0, Kind::grain, r, s.material.density, Vec3(0, 0, 0), Vec3(0.5 * v, 0, 0));
  s.particles.add(1, Kind::grain, r, s.material.density, Vec3(2 * r + gap, 2e-6, 0),
                  Vec3(-0.5 * v, 0.02, 0));
  s.numerics.skin = 2e-6;
  s.numerics.dt = 0.8 * critical_time_step(s);
  s.initialize();
  const int steps = 40;  // the approach (about 3 steps), the contact (13) and the flight after
  System uninterrupted = s;
  uninterrupted.run(steps);
  int touched = 0;
  for (int split = 1; split < steps; ++split) {
    System first = s;
    first.run(split);
    touched += first.pairs.size() > 0 && first.pairs.active(0);
    const std::string path = dir.file("split" + std::to_string(split) + ".h5");
    write_checkpoint(path, first, sample_extras());
    LoadedCheckpoint loaded = read_checkpoint(path);
    loaded.system.run(steps - split);
    EXPECT_EQ(state_hash(loaded.system), state_hash(uninterrupted)) << "split at step " << split;
    EXPECT_TRUE(loaded.system.particles.v == uninterrupted.particles.v) << "split " << split;
  }
  EXPECT_GT(touched, 8);  // the splits really fell inside the contact
}

TEST(Checkpoint, RoundTripsTheStateAndTheExtras) {
  ScratchDir dir;
  const std::string path = dir.file("state.h5");
  System s = make_scene(Boundary::walls);
  s.run(300);
  s.numerics.mass_scale = 1.0;  // the defaults, but set explicitly: every field is stored
  s.material.dashpot_mode = DashpotMode::slip_cut;
  const CheckpointExtras extras = sample_extras();
  write_checkpoint(path, s, extras);
  const LoadedCheckpoint loaded = read_checkpoint(path);
  const System& r = loaded.system;

  EXPECT_EQ(loaded.state_hash, state_hash(s));
  EXPECT_EQ(r.particles.id, s.particles.id);
  EXPECT_EQ(r.particles.kind, s.particles.kind);
  EXPECT_EQ(r.particles.wraps, s.particles.wraps);
  EXPECT_EQ(r.step, s.step);
  EXPECT_EQ(r.time, s.time);
  EXPECT_EQ(r.material.dashpot_mode, DashpotMode::slip_cut);
  EXPECT_EQ(r.walls.list.size(), 2u);
  EXPECT_EQ(r.walls.top().pebbles, s.walls.top().pebbles);
  EXPECT_EQ(r.pairs.size(), s.pairs.size());
  EXPECT_EQ(r.particles.inv_mass, s.particles.inv_mass);

  EXPECT_EQ(loaded.extras.experiment, extras.experiment);
  EXPECT_EQ(loaded.extras.kind, extras.kind);
  EXPECT_EQ(loaded.extras.controller, extras.controller);
  EXPECT_EQ(loaded.extras.events, extras.events);
  EXPECT_EQ(loaded.extras.model, extras.model);
  ASSERT_EQ(loaded.extras.series.size(), extras.series.size());
  for (size_t k = 0; k < extras.series.size(); ++k) {
    EXPECT_EQ(loaded.extras.series[k].name, extras.series[k].name);
    EXPECT_EQ(loaded.extras.series[k].columns, extras.series[k].columns);
    EXPECT_EQ(loaded.extras.series[k].rows, extras.series[k].rows);
  }
}

TEST(Checkpoint, EmptyExtrasRoundTrip) {
  ScratchDir dir;
  const std::string path = dir.file("bare.h5");
  const System s = make_scene(Boundary::periodic);
  write_checkpoint(path, s, CheckpointExtras{});
  const LoadedCheckpoint loaded = read_checkpoint(path);
  EXPECT_TRUE(loaded.extras.controller.is_null());
  EXPECT_TRUE(loaded.extras.model.is_null());
  EXPECT_TRUE(loaded.extras.events.empty());
  EXPECT_TRUE(loaded.extras.series.empty());
  EXPECT_TRUE(loaded.system.walls.list.empty());
}

TEST(Checkpoint, WritesTheDocumentedLayout) {
  ScratchDir dir;
  const std::string path = dir.file("layout.h5");
  System s = make_scene(Boundary::walls);
  s.run(50);
  write_checkpoint(path, s, sample_extras());
  const hdf5::File f = hdf5::File::open_read_only(path);
  EXPECT_EQ(f.int64_attribute("/meta", "format_version"), checkpoint_format_version);
  EXPECT_EQ(f.string_attribute("/meta", "engine_version"), engine_version());
  EXPECT_TRUE(std::regex_match(f.string_attribute("/meta", "created_utc"),
                               std::regex(R"(\d{4}-\d\d-\d\dT\d\d:\d\d:\d\dZ)")));
  EXPECT_EQ(f.string_attribute("/meta", "state_hash"), state_hash(s));
  EXPECT_EQ(f.string_attribute("/meta", "experiment"), "quick");
  EXPECT_EQ(f.string_attribute("/meta", "kind"), "consolidated");
  const size_t n = s.particles.size();
  EXPECT_EQ(f.read_vec3s("/particles/position", n), s.particles.x);
  EXPECT_EQ(f.read_vector<uint8_t>("/particles/kind", n).back(), 1);  // last pebble is a wall
  const size_t m = s.stored_contacts().size();
  EXPECT_EQ(f.read_images("/contacts/image", m).size(), m);
  EXPECT_EQ(f.read_vector<uint8_t>("/contacts/flags", m).front() & 1, 1);  // all stored are active
  EXPECT_EQ(f.uint64_attribute("/cell", "step"), 50u);
  EXPECT_EQ(f.read_vector<uint32_t>("/walls/1/pebbles"), s.walls.top().pebbles);
  EXPECT_EQ(f.double_attribute("/numerics", "dt"), s.numerics.dt);
  EXPECT_EQ(f.double_attribute("/material", "mu_r"), s.material.mu_r);
  EXPECT_EQ(f.string_attribute("/series/10_stage10", "columns"), "step,time,p");
  EXPECT_EQ(f.read_strings("/provenance").size(), 2u);
  EXPECT_EQ(nlohmann::json::parse(f.read_string("/model")), sample_extras().model);
}

TEST(Checkpoint, SuccessfulWriteLeavesNoTemporary) {
  ScratchDir dir;
  const std::string path = dir.file("out.h5");
  write_checkpoint(path, make_scene(Boundary::periodic), sample_extras());
  EXPECT_TRUE(std::filesystem::exists(path));
  EXPECT_FALSE(std::filesystem::exists(temporary_path_for(path)));
}

TEST(Checkpoint, AFailedWriteKeepsThePreviousFileAndRemovesTheTemporary) {
  ScratchDir dir;
  const std::string path = dir.file("out.h5");
  const System s = make_scene(Boundary::periodic);
  write_checkpoint(path, s, sample_extras());
  const std::string before = test::read_whole_file(path);

  // Fails half-way through writing: HDF5 strings cannot hold NUL.
  System later = s;
  later.run(10);
  CheckpointExtras bad = sample_extras();
  bad.kind = std::string("shea\0red", 8);
  const std::string error = error_of([&] { write_checkpoint(path, later, bad); });
  EXPECT_EQ(error, path +
                       ": attribute kind of /meta: text contains a NUL character, which HDF5 "
                       "strings cannot hold");
  EXPECT_EQ(test::read_whole_file(path), before);
  EXPECT_FALSE(std::filesystem::exists(temporary_path_for(path)));
  EXPECT_EQ(read_checkpoint(path).state_hash, state_hash(s));
}

TEST(Checkpoint, RefusesWhatCouldNotBeReadBack) {
  ScratchDir dir;
  const std::string path = dir.file("out.h5");
  System uninitialised;
  uninitialised.particles.add(1, Kind::grain, 1e-3, 2650.0, Vec3(0.5, 0.5, 0.5));
  EXPECT_THROW(write_checkpoint(path, uninitialised, {}), std::invalid_argument);

  CheckpointExtras ragged = sample_extras();
  ragged.series[0].rows[1].push_back(3.0);
  EXPECT_THROW(write_checkpoint(path, make_scene(Boundary::periodic), ragged),
               std::invalid_argument);
  CheckpointExtras comma = sample_extras();
  comma.series[0].columns[0] = "sigma_xx,sigma_yy";
  EXPECT_THROW(write_checkpoint(path, make_scene(Boundary::periodic), comma),
               std::invalid_argument);
  EXPECT_FALSE(std::filesystem::exists(path));
}

TEST(Checkpoint, TruncatedFilesAreClearErrors) {
  ScratchDir dir;
  const std::string path = dir.file("full.h5");
  System s = make_scene(Boundary::walls);
  s.run(20);
  write_checkpoint(path, s, sample_extras());
  const std::string bytes = test::read_whole_file(path);
  for (const double fraction : {0.0, 0.001, 0.1, 0.5, 0.9, 0.999}) {
    const std::string cut = dir.file("cut.h5");
    std::ofstream(cut, std::ios::binary | std::ios::trunc)
        .write(bytes.data(), static_cast<std::streamsize>(fraction * bytes.size()));
    const std::string error = error_of([&] { read_checkpoint(cut); });
    EXPECT_TRUE(starts_with(error, cut + ": ")) << fraction << ": " << error;
  }
  const std::string cut = dir.file("cut.h5");
  std::ofstream(cut, std::ios::binary | std::ios::trunc).write(bytes.data(), bytes.size() / 2);
  EXPECT_TRUE(starts_with(error_of([&] { read_checkpoint(cut); }),
                          cut + ": cannot open as HDF5 (the file is damaged or truncated)"));
}

TEST(Checkpoint, FilesThatAreNoCheckpointAreClearErrors) {
  ScratchDir dir;
  const std::string text = dir.file("text.h5");
  std::ofstream(text) << "x,y,z\n1,2,3\n";
  EXPECT_EQ(error_of([&] { read_checkpoint(text); }),
            text + ": not an HDF5 file (no HDF5 signature)");
  const std::string missing = dir.file("missing.h5");
  EXPECT_EQ(error_of([&] { read_checkpoint(missing); }),
            missing + ": cannot open: No such file or directory");
  const std::string other = dir.file("other.h5");
  hdf5::File::create(other).close();
  EXPECT_EQ(error_of([&] { read_checkpoint(other); }),
            other + ": attribute format_version of /meta: missing (no object /meta)");
}

TEST(Checkpoint, AlteredContentIsAHashMismatch) {
  ScratchDir dir;
  const std::string path = dir.file("altered.h5");
  System s = make_scene(Boundary::lees_edwards);
  s.run(30);
  write_checkpoint(path, s, sample_extras());
  {
    hdf5::File f = hdf5::File::open_read_write(path);
    std::vector<Vec3> x = f.read_vec3s("/particles/position");
    x[7].z() = std::nextafter(x[7].z(), 1.0);
    f.write_vec3s("/particles/position", x);
    f.close();
  }
  const std::string error = error_of([&] { read_checkpoint(path); });
  EXPECT_TRUE(starts_with(
      error, path + ": stored state hash " + state_hash(s) + " does not match its content"))
      << error;
}

TEST(Checkpoint, AlteredContactHistoryIsAHashMismatch) {
  ScratchDir dir;
  const std::string path = dir.file("altered.h5");
  System s = make_scene(Boundary::periodic);
  s.run(30);
  write_checkpoint(path, s, sample_extras());
  {
    hdf5::File f = hdf5::File::open_read_write(path);
    std::vector<uint8_t> flags = f.read_vector<uint8_t>("/contacts/flags");
    flags.back() ^= 2;  // toggle slip
    f.write_vector("/contacts/flags", flags);
    f.close();
  }
  EXPECT_NE(error_of([&] { read_checkpoint(path); }).find("does not match its content"),
            std::string::npos);
}

TEST(Checkpoint, AnotherFormatVersionIsRefused) {
  ScratchDir dir;
  const std::string path = dir.file("future.h5");
  write_checkpoint(path, make_scene(Boundary::periodic), sample_extras());
  {
    hdf5::File f = hdf5::File::open_read_write(path);
    f.set_int64_attribute("/meta", "format_version", checkpoint_format_version + 1);
    f.close();
  }
  EXPECT_EQ(error_of([&] { read_checkpoint(path); }),
            path + ": checkpoint format version 4, this build reads version 3");
}

TEST(Checkpoint, ADatasetOfTheWrongShapeIsNamed) {
  ScratchDir dir;
  const std::string path = dir.file("shape.h5");
  const System s = make_scene(Boundary::periodic);
  write_checkpoint(path, s, sample_extras());
  {
    hdf5::File f = hdf5::File::open_read_write(path);
    f.write_vector("/particles/radius", std::vector<double>(3, 1e-3));
    f.close();
  }
  EXPECT_EQ(error_of([&] { read_checkpoint(path); }),
            path + ": dataset /particles/radius: has shape [3], expected [" +
                std::to_string(s.particles.size()) + "]");
}

TEST(Checkpoint, OutOfRangeValuesAreNamedNotCrashedOn) {
  ScratchDir dir;
  const std::string path = dir.file("range.h5");
  write_checkpoint(path, make_scene(Boundary::walls), sample_extras());
  {
    hdf5::File f = hdf5::File::open_read_write(path);
    f.write_vector("/walls/0/pebbles", std::vector<uint32_t>{0, 100000});
    f.close();
  }
  EXPECT_EQ(error_of([&] { read_checkpoint(path); }),
            path + ": dataset /walls/0/pebbles: pebble index 100000 is beyond the 80 particles");
}

}  // namespace
}  // namespace dem::pipeline

// HDF5 1.10 leaks a little on some error paths while reading damaged metadata (the test below
// provokes hundreds of those). That is the library's, not ours; keep LeakSanitizer builds
// (DEM_SANITIZE) green. Without a sanitizer this hook is never called.
extern "C" const char* __lsan_default_suppressions() {
  return "leak:libhdf5\n";
}

namespace dem::pipeline {
namespace {

// Damage anywhere in the file (here: 8 flipped bytes at offsets all over it) must give either a
// clean error or, where the bytes were unused or outside the state, a clean read; never a crash.
// Metadata is checksummed (HDF5 1.8 format) and text is stored fixed-length for this.
TEST(Checkpoint, DamageAnywhereIsAnErrorOrHarmlessNeverACrash) {
  ScratchDir dir;
  const std::string path = dir.file("intact.h5");
  System s = make_scene(Boundary::walls);
  s.run(20);
  write_checkpoint(path, s, sample_extras());
  const std::string bytes = test::read_whole_file(path);
  const std::string damaged = dir.file("damaged.h5");
  size_t refused = 0;
  for (size_t offset = 0; offset + 8 <= bytes.size(); offset += 61) {
    std::string copy = bytes;
    for (size_t b = 0; b < 8; ++b) copy[offset + b] ^= static_cast<char>(0xa5);
    std::ofstream(damaged, std::ios::binary | std::ios::trunc)
        .write(copy.data(), static_cast<std::streamsize>(copy.size()));
    try {
      const LoadedCheckpoint loaded = read_checkpoint(damaged);
      EXPECT_EQ(loaded.state_hash, state_hash(s)) << "offset " << offset;
    } catch (const std::runtime_error& e) {
      EXPECT_TRUE(starts_with(e.what(), damaged + ": ")) << "offset " << offset << ": " << e.what();
      ++refused;
    }
  }
  EXPECT_GT(refused, 0u);
}

}  // namespace
}  // namespace dem::pipeline
