#pragma once
// The simulated scene: particles, cell, walls, contacts, and the time stepping that ties them
// together. No file I/O here; the pipeline reads and writes this state.
#include <cstdint>
#include <vector>

#include "dem/cell.hpp"
#include "dem/contacts.hpp"
#include "dem/energy_ledger.hpp"
#include "dem/material.hpp"
#include "dem/neighbor_search.hpp"
#include "dem/particles.hpp"
#include "dem/thread_balance.hpp"
#include "dem/time_step.hpp"
#include "dem/walls.hpp"

namespace dem {

struct PairEnergySum;

// A particle's force or torque sum padded to four doubles, so that a pair adds onto it with one
// vector operation (component by component, the same additions as on a Vec3).
struct alignas(32) PaddedSum {
  double v[4];
};

struct NumericsSettings {
  double dt = 0.0;          // s, time step (see critical_time_step)
  double skin = 0.0;        // m, Verlet skin added to the contact distance
  double mass_scale = 1.0;  // density scaling factor lambda on every mass and inertia
  // Book work and dissipation in System::energy (costs a few per cent of a step).
  bool track_energy = true;
  // At each rebuild of the neighbour list the step is cut, where it exceeds it, to this
  // fraction of the sliding dashpots' stability limit over the contacts touching then
  // (sliding_dashpot_step_limit): a packing that densifies within a stage keeps its viscous
  // modes stable. The step only ever shrinks, and only at rebuilds, so the cut is the same
  // whatever the thread count and wherever a run is split. 0 leaves the step alone.
  double sliding_dashpot_fraction = 0.0;
  // How many rebuilds cut the step since the scene was made or restored (bookkeeping).
  uint64_t step_cuts = 0;
};

class System {
 public:
  Particles particles;
  Cell cell;
  Walls walls;
  Material material;
  NumericsSettings numerics;
  uint64_t step = 0;
  double time = 0.0;  // s

  // Neighbour-list reference: wrapped positions and the cell at the last rebuild. Part of the
  // state, so that a restarted run rebuilds the very same list.
  std::vector<Vec3> reference_positions;
  Cell reference_cell;
  uint64_t rebuild_count = 0;

  PairList pairs;
  // Work and dissipation accumulated since the scene was made (bookkeeping, not dynamics).
  EnergyLedger energy;

  // Checks the scene, derives inverse masses and builds the first neighbour list. Throws
  // std::invalid_argument with a message naming the offending value.
  void initialize();
  // After a restart: rebuild the list from the stored reference and attach stored histories.
  void restore(const std::vector<StoredContact>& histories);
  // Active contact histories with their keys, sorted by key: what a checkpoint stores.
  std::vector<StoredContact> stored_contacts() const;
  // The same in pair order (what a rebuild carries over).
  std::vector<StoredContact> live_contacts() const;

  // Contact forces at the current step, reduced onto particles and walls.
  void compute_forces();
  // Leap-frog update of velocities and positions with the current forces, wall kinematics
  // and cell rates; rebuilds the neighbour list when the skin is used up.
  void advance();
  void run(uint64_t steps) {
    for (uint64_t s = 0; s < steps; ++s) {
      compute_forces();
      advance();
    }
  }

  // Adds the homogeneous velocity field of a change of strain rates to every grain, so that
  // a new loading rate starts as affine motion instead of a wave from the boundaries.
  // rate_change: extension rates per axis (1/s); shear_change: engineering d(gamma)/dt (1/s)
  // of a flow in x with gradient in z. The contacts' own momenta move with the kick.
  void add_affine_velocity(const Vec3& rate_change, double shear_change);

  // Position along z of the specimen's centre (walls: mid-plane between them; else Lz/2).
  double centre_z() const;
  // Volume the grains occupy: Lx Ly times the wall gap, or the cell volume without walls.
  double volume() const;
  double grain_volume() const;

  // Density scaling lambda on every mass and inertia, applied to a live scene: the inverse
  // masses and the per-pair constants follow.
  void set_mass_scale(double lambda);

  void rebuild();
  // Cuts numerics.dt to numerics.sliding_dashpot_fraction of the sliding dashpots' limit over
  // the contacts touching now, where it exceeds it (advance calls it after each rebuild).
  void hold_step_to_sliding_dashpots();

  // Relative speeds, one per thread, to share the work by in place of the measured ones: a
  // test's way to give the threads uneven shares (which never changes a bit). Empty: measured.
  std::vector<double> fixed_thread_speeds;
  // How compute_forces goes through a block of pairs: dense (batches of consecutive pairs) or
  // sparse (batches of the live ones), chosen per block by its share of live pairs, or forced
  // either way by a test or a benchmark. The bits are the same every way.
  enum class PairSweep { by_live_share, dense, sparse };
  PairSweep pair_sweep = PairSweep::by_live_share;

 private:
  double largest_radius = 0.0;  // m, over all particles: derived, set with the list
  // Force (N) and torque (N m) sums of each particle's inner pairs (PaddedSum); copied into
  // the particles after each step.
  std::vector<PaddedSum> inner_force, inner_torque;
  // The energy ledger's dashpot heat (track_energy, a damped law): the dashpots' part of the
  // inner sums and of the crossing pairs' shares, and per particle the rate at which their
  // power changes over the step, F_d . F / m + M_d . T / I (W/s). The dashpot shares are valid
  // for the list of version damp_share_version (UINT64_MAX: not since a step without the
  // ledger), and zeroed before the first step of another.
  std::vector<PaddedSum> inner_damp_force, inner_damp_torque;
  std::vector<PairList::Share> damp_share;
  std::vector<double> damp_power_change;
  uint64_t damp_share_version = UINT64_MAX;
  // Per thread: its particles with a share from a pair another thread evaluates (scratch),
  // each list on its own cache line.
  struct alignas(64) ParticleList {
    std::vector<uint32_t> index;
  };
  std::vector<ParticleList> border_particles;
  // Per thread: the live pairs of the range it evaluates sparse (scratch).
  std::vector<ParticleList> live_scratch;
  // Live pairs of each block and chunk of crossing pairs at their last evaluation, for the
  // list of list version live_list_version (UINT32_MAX: not evaluated since the rebuild).
  std::vector<uint32_t> item_live;
  uint64_t live_list_version = UINT64_MAX;
  // The last search's candidate pairs and the histories a rebuild carries over: kept so that
  // a rebuild reuses their memory (fresh megabytes cost page faults each time, which on some
  // hosts took longer than the search).
  std::vector<PairCandidate> candidates;
  std::vector<StoredContact> live_histories;
  // Who owns which blocks and chunks of crossing pairs in the step being taken, the pairs
  // that gives each thread, and the measured speeds the shares follow.
  std::vector<ThreadShare> thread_plan;
  std::vector<double> thread_plan_pairs;
  ThreadSpeeds thread_speeds;
  uint64_t list_version = 0, planned_list_version = UINT64_MAX;
  bool speeds_changed = false;

  void collect_live_contacts(std::vector<StoredContact>& out) const;
  void validate_scene() const;
  void derive_masses();
  void wrap_positions();
  // Re-orders the particles along a Morton curve of their positions (ties by id), so that
  // neighbours in space are neighbours in memory; wall pebble indices follow.
  void sort_particles_spatially();
  void build_pairs(const std::vector<StoredContact>* histories, bool strict);
  void set_wall_kinematics();
  // Several threads only where the work pays for them (a big scene with at least two blocks).
  bool run_parallel() const;
  StepWork step_work() const;
  // Brings thread_plan up to date for a team of `threads`: on a new list or new speeds; a
  // block moves between threads only where that is expected to save 3 % of the step.
  void plan_thread_shares(int threads);
  // Thread `thread`'s share: the plan's, or the even one where the team is not as planned.
  ThreadShare share_of(int thread, int threads) const;
  // Sizes the force loop's scratch for `items` blocks and chunks of crossing pairs, and the
  // dashpot shares where the ledger of a damped law books them.
  void prepare_force_scratch(uint32_t items, bool ledger_dashpots);
  // Whether block or chunk `item` is evaluated sparse this step.
  bool sweeps_sparse(uint32_t item, uint32_t pairs_in_item) const;
  template <bool Track, class Law>
  void compute_forces_with(const Law& law);
  // The ledger's terms of a step: the pairs' heat and work, added in item order; the
  // dashpots' centred-velocity correction; the walls' forces and the work they take.
  void book_pair_energy(const std::vector<PairEnergySum>& item_energy);
  void book_dashpot_power_change();
  void sum_wall_loads(bool track_energy);
  template <bool Track, bool Inner, class Law>
  uint32_t evaluate_pairs(const Law& law, uint32_t begin, uint32_t end, PairEnergySum& sum,
                          bool sparse);
};

}  // namespace dem
