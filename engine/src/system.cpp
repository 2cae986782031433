#include "dem/system.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>
#include <sstream>
#include <stdexcept>
#include <unordered_map>

#include "dem/contact_kinematics.hpp"
#include "dem/neighbor_search.hpp"

namespace dem {

namespace {

[[noreturn]] void fail(const std::string& what) {
  throw std::invalid_argument(what);
}

bool finite(const Vec3& v) {
  return std::isfinite(v.x()) && std::isfinite(v.y()) && std::isfinite(v.z());
}

// Below this many items a parallel loop costs more in thread wake-ups than it saves.
constexpr long parallel_threshold = 2048;

using HistoryMap = std::unordered_map<ContactKey, ContactHistory, ContactKeyHash>;

ContactKey key_of(const Particles& p, uint32_t i, uint32_t j, const Image& k) {
  return {p.id[i], p.id[j], k - p.wraps[j] + p.wraps[i]};
}

}  // namespace

void System::validate_scene() const {
  validate(material);
  const Particles& p = particles;
  if (p.size() == 0) fail("the scene has no particles");
  if (!(numerics.dt > 0.0) || !std::isfinite(numerics.dt))
    fail("numerics.dt = " + std::to_string(numerics.dt) + " s must be > 0");
  if (!(numerics.skin >= 0.0) || !std::isfinite(numerics.skin))
    fail("numerics.skin = " + std::to_string(numerics.skin) + " m must be >= 0");
  if (!(numerics.mass_scale > 0.0) || !std::isfinite(numerics.mass_scale))
    fail("numerics.density_scaling = " + std::to_string(numerics.mass_scale) + " must be > 0");
  for (int a = 0; a < 3; ++a)
    if (!(cell.lengths[a] > 0.0) || !std::isfinite(cell.lengths[a]))
      fail("cell length along axis " + std::to_string(a) + " = " + std::to_string(cell.lengths[a]) +
           " m must be > 0");
  if (cell.lees_edwards && !(cell.periodic[0] && cell.periodic[2]))
    fail("Lees-Edwards shear needs periodic x and z");
  if (walls.present() && cell.periodic[2]) fail("walls bound z, so z must not be periodic");
  const size_t n = p.size();
  for (const std::vector<double>* a : {&p.radius, &p.mass, &p.inertia})
    if (a->size() != n) fail("particle arrays differ in length");
  if (p.kind.size() != n || p.x.size() != n || p.v.size() != n || p.w.size() != n)
    fail("particle arrays differ in length");
  for (size_t w = 0; w < walls.list.size(); ++w)
    for (uint32_t i : walls.list[w].pebbles)
      if (i >= n || p.kind[i] != Kind::wall)
        fail("wall " + std::to_string(w) + " lists particle index " + std::to_string(i) +
             ", which is not a wall pebble");
  if (!walls.list.empty() && !walls.present()) fail("a scene has either no walls or two");
  std::unordered_map<uint64_t, size_t> seen;
  for (size_t i = 0; i < p.size(); ++i) {
    std::ostringstream who;
    who << "particle " << p.id[i];
    if (!(p.radius[i] > 0.0) || !std::isfinite(p.radius[i]))
      fail(who.str() + ": radius " + std::to_string(p.radius[i]) + " m must be > 0");
    if (!(p.mass[i] > 0.0) || !std::isfinite(p.mass[i]))
      fail(who.str() + ": mass " + std::to_string(p.mass[i]) + " kg must be > 0");
    if (!finite(p.x[i]) || !finite(p.v[i]) || !finite(p.w[i]))
      fail(who.str() + ": position, velocity or spin is not finite");
    if (!seen.emplace(p.id[i], i).second) fail(who.str() + ": id is used twice");
  }
}

void System::derive_masses() {
  Particles& p = particles;
  p.inv_mass.resize(p.size());
  p.inv_inertia.resize(p.size());
  p.force.resize(p.size(), Vec3::Zero());
  p.torque.resize(p.size(), Vec3::Zero());
  if (p.wraps.size() != p.size()) p.wraps.resize(p.size(), Image::Zero());
  for (size_t i = 0; i < p.size(); ++i) {
    const bool free = p.kind[i] == Kind::grain;
    p.inv_mass[i] = free ? 1.0 / (numerics.mass_scale * p.mass[i]) : 0.0;
    p.inv_inertia[i] = free ? 1.0 / (numerics.mass_scale * p.inertia[i]) : 0.0;
  }
}

void System::initialize() {
  validate_scene();
  derive_masses();
  rebuild();
}

void System::restore(const std::vector<StoredContact>& histories) {
  validate_scene();
  derive_masses();
  if (reference_positions.size() != particles.size())
    fail("neighbour reference has " + std::to_string(reference_positions.size()) +
         " positions for " + std::to_string(particles.size()) + " particles");
  build_pairs(&histories, true);
}

void System::wrap_positions() {
  Particles& p = particles;
  const Vec3& L = cell.lengths;
  for (size_t i = 0; i < p.size(); ++i) {
    Vec3& x = p.x[i];
    // z first: a Lees-Edwards crossing also shifts x.
    for (int a : {2, 0, 1}) {
      if (!cell.periodic[a]) continue;
      int n = static_cast<int>(std::floor(x[a] / L[a]));
      if (n == 0) continue;
      Image e = Image::Zero();
      e[a] = n;
      x -= cell.image_shift(e);
      p.v[i] -= cell.image_velocity(e);
      p.wraps[i] += e;
      // Round-off can leave x exactly at L after subtracting; keep [0, L).
      if (x[a] >= L[a]) x[a] -= L[a], p.wraps[i][a] += 1;
      if (x[a] < 0.0) x[a] = 0.0;
    }
  }
}

void System::rebuild() {
  // Collect the live histories under keys that do not depend on how particles are wrapped.
  std::vector<StoredContact> live = stored_contacts();
  wrap_positions();
  sort_particles_spatially();
  reference_positions = particles.x;
  reference_cell = cell;
  ++rebuild_count;
  // A live history without a pair now belongs to spheres that separated; it would be
  // cleared at the next evaluation anyway.
  build_pairs(&live, false);
}

namespace {

// Interleaves the low 21 bits of three integers: the Morton (Z-order) code.
uint64_t spread_bits(uint64_t v) {
  v &= 0x1FFFFF;
  v = (v | v << 32) & 0x1F00000000FFFFull;
  v = (v | v << 16) & 0x1F0000FF0000FFull;
  v = (v | v << 8) & 0x100F00F00F00F00Full;
  v = (v | v << 4) & 0x10C30C30C30C30C3ull;
  v = (v | v << 2) & 0x1249249249249249ull;
  return v;
}

template <class T>
void permute(std::vector<T>& values, const std::vector<uint32_t>& order) {
  std::vector<T> out(values.size());
  for (size_t k = 0; k < order.size(); ++k) out[k] = values[order[k]];
  values.swap(out);
}

}  // namespace

void System::sort_particles_spatially() {
  Particles& p = particles;
  const size_t n = p.size();
  if (n < 2) return;
  Vec3 lo = p.x[0], hi = p.x[0];
  for (const Vec3& x : p.x) lo = lo.cwiseMin(x), hi = hi.cwiseMax(x);
  // Cells of about one grain diameter: finer ordering buys nothing.
  double rmax = 0.0;
  for (double r : p.radius) rmax = std::max(rmax, r);
  const double cell_size = std::max(2.0 * rmax, 1e-300);
  std::vector<std::pair<uint64_t, uint64_t>> code(n);  // (Morton code, id)
  for (size_t i = 0; i < n; ++i) {
    uint64_t c[3];
    for (int a = 0; a < 3; ++a)
      c[a] = static_cast<uint64_t>(std::min((p.x[i][a] - lo[a]) / cell_size, 2097151.0));
    code[i] = {spread_bits(c[0]) | spread_bits(c[1]) << 1 | spread_bits(c[2]) << 2, p.id[i]};
  }
  std::vector<uint32_t> order(n);
  for (size_t i = 0; i < n; ++i) order[i] = static_cast<uint32_t>(i);
  std::sort(order.begin(), order.end(), [&](uint32_t a, uint32_t b) { return code[a] < code[b]; });
  bool identity = true;
  for (size_t k = 0; k < n && identity; ++k) identity = order[k] == k;
  if (identity) return;
  permute(p.id, order);
  permute(p.kind, order);
  permute(p.radius, order);
  permute(p.mass, order);
  permute(p.inertia, order);
  permute(p.x, order);
  permute(p.v, order);
  permute(p.w, order);
  permute(p.wraps, order);
  permute(p.inv_mass, order);
  permute(p.inv_inertia, order);
  permute(p.force, order);
  permute(p.torque, order);
  std::vector<uint32_t> new_index(n);
  for (size_t k = 0; k < n; ++k) new_index[order[k]] = static_cast<uint32_t>(k);
  for (Wall& wall : walls.list)
    for (uint32_t& i : wall.pebbles) i = new_index[i];
}

std::vector<StoredContact> System::stored_contacts() const {
  std::vector<StoredContact> out;
  for (size_t c = 0; c < pairs.size(); ++c)
    if (pairs.history[c].active)
      out.push_back(
          {key_of(particles, pairs.p1[c], pairs.p2[c], pairs.image[c]), pairs.history[c]});
  std::sort(out.begin(), out.end(),
            [](const StoredContact& a, const StoredContact& b) { return a.key < b.key; });
  return out;
}

void System::build_pairs(const std::vector<StoredContact>* histories, bool strict) {
  HistoryMap known;
  if (histories)
    for (const StoredContact& s : *histories) known.emplace(s.key, s.history);

  std::vector<PairCandidate> found;
  find_pairs(reference_positions, particles.radius, particles.kind, reference_cell, numerics.skin,
             found);
  PairList& pl = pairs;
  const size_t m = found.size();
  pl.p1.resize(m);
  pl.p2.resize(m);
  pl.image.resize(m);
  pl.history.assign(m, ContactHistory{});
  pl.force.assign(m, Vec3::Zero());
  pl.moment1.assign(m, Vec3::Zero());
  pl.moment2.assign(m, Vec3::Zero());
  pl.normal_spring.assign(m, 0.0);
  size_t attached = 0;
  for (size_t c = 0; c < m; ++c) {
    uint32_t i = found[c].a, j = found[c].b;
    Image k = found[c].image;
    if (particles.id[i] > particles.id[j]) {
      std::swap(i, j);
      k = -k;
    }
    pl.p1[c] = i;
    pl.p2[c] = j;
    pl.image[c] = k;
    if (!known.empty()) {
      auto it = known.find(key_of(particles, i, j, k));
      if (it != known.end()) {
        pl.history[c] = it->second;
        ++attached;
      }
    }
  }
  if (strict && histories && attached != histories->size())
    fail(std::to_string(histories->size() - attached) +
         " stored contact histories have no pair in the neighbour list (state inconsistent)");

  // Per-particle slots, filled in pair order so every reduction has a fixed order.
  const size_t n = particles.size();
  pl.offset.assign(n + 1, 0);
  for (size_t c = 0; c < m; ++c) {
    ++pl.offset[pl.p1[c] + 1];
    ++pl.offset[pl.p2[c] + 1];
  }
  for (size_t i = 0; i < n; ++i) pl.offset[i + 1] += pl.offset[i];
  pl.slot.resize(pl.offset[n]);
  std::vector<uint32_t> fill(pl.offset.begin(), pl.offset.end() - 1);
  for (size_t c = 0; c < m; ++c) {
    pl.slot[fill[pl.p1[c]]++] = static_cast<uint32_t>(2 * c);
    pl.slot[fill[pl.p2[c]]++] = static_cast<uint32_t>(2 * c + 1);
  }
}

bool System::needs_rebuild() const {
  const Particles& p = particles;
  double max2 = 0.0;
  const long n = static_cast<long>(p.size());
  const bool parallel_worth_it = n > parallel_threshold;
#pragma omp parallel for reduction(max : max2) schedule(static) if (parallel_worth_it)
  for (long i = 0; i < n; ++i)
    max2 = std::max(max2, (p.x[i] - reference_positions[i]).squaredNorm());
  double drift = std::abs(cell.shear_offset - reference_cell.shear_offset);
  for (int a = 0; a < 3; ++a) drift += std::abs(cell.lengths[a] - reference_cell.lengths[a]);
  return 2.0 * std::sqrt(max2) + drift > numerics.skin;
}

template <class Law>
void System::compute_forces_with(const Law& law) {
  Particles& p = particles;
  PairList& pl = pairs;
  const double dt = numerics.dt;
  const long m = static_cast<long>(pl.size());
  bool parallel_worth_it = m > parallel_threshold;
#pragma omp parallel for schedule(static) if (parallel_worth_it)
  for (long c = 0; c < m; ++c) {
    const uint32_t i = pl.p1[c], j = pl.p2[c];
    const Image& k = pl.image[c];
    const bool shifted = k != Image::Zero();
    const Vec3 x2 = shifted ? Vec3(p.x[j] + cell.image_shift(k)) : p.x[j];
    const Vec3 v2 = shifted ? Vec3(p.v[j] + cell.image_velocity(k)) : p.v[j];
    ContactKinematics kin;
    double l1, l2;
    if (!contact_kinematics({p.x[i], p.v[i], p.w[i], p.radius[i], p.inv_mass[i]},
                            {x2, v2, p.w[j], p.radius[j], p.inv_mass[j]}, dt, kin, l1, l2)) {
      pl.history[c] = ContactHistory{};
      pl.force[c].setZero();
      pl.moment1[c].setZero();
      pl.moment2[c].setZero();
      pl.normal_spring[c] = 0.0;
      continue;
    }
    const ContactResult r = law.evaluate(kin, pl.history[c]);
    pl.force[c] = r.force;
    pl.normal_spring[c] = r.normal_spring;
    contact_moments(kin.normal, l1, l2, r.force, r.rolling_moment, pl.moment1[c], pl.moment2[c]);
  }
  const long n = static_cast<long>(p.size());
  parallel_worth_it = n > parallel_threshold;
#pragma omp parallel for schedule(static) if (parallel_worth_it)
  for (long i = 0; i < n; ++i) {
    Vec3 f = Vec3::Zero(), t = Vec3::Zero();
    for (uint32_t s = pl.offset[i]; s < pl.offset[i + 1]; ++s) {
      const uint32_t slot = pl.slot[s];
      const uint32_t c = slot >> 1;
      if (slot & 1u) {
        f += pl.force[c];
        t += pl.moment2[c];
      } else {
        f -= pl.force[c];
        t += pl.moment1[c];
      }
    }
    p.force[i] = f;
    p.torque[i] = t;
  }
  for (Wall& wall : walls.list) {
    Vec3 f = Vec3::Zero();
    for (uint32_t i : wall.pebbles) f += p.force[i];
    wall.force_on_wall = f;
  }
}

void System::compute_forces() {
  with_law(material, [this](const auto& law) { compute_forces_with(law); });
}

void System::set_wall_kinematics() {
  Particles& p = particles;
  for (const Wall& wall : walls.list) {
    for (uint32_t i : wall.pebbles) {
      // Pebbles follow the lateral strain of the periodic cell, as their images do.
      p.v[i] = wall.velocity +
               Vec3(cell.strain_rate.x() * p.x[i].x(), cell.strain_rate.y() * p.x[i].y(), 0.0);
      p.w[i].setZero();
    }
  }
}

void System::advance() {
  Particles& p = particles;
  const double dt = numerics.dt;
  set_wall_kinematics();
  const long n = static_cast<long>(p.size());
  const bool parallel_worth_it = n > parallel_threshold;
#pragma omp parallel for schedule(static) if (parallel_worth_it)
  for (long i = 0; i < n; ++i) {
    if (p.kind[i] == Kind::grain) {
      p.v[i] += p.force[i] * (p.inv_mass[i] * dt);
      p.w[i] += p.torque[i] * (p.inv_inertia[i] * dt);
    }
    p.x[i] += p.v[i] * dt;
  }
  for (Wall& wall : walls.list) {
    wall.z += wall.velocity.z() * dt;
    wall.displacement += wall.velocity * dt;
  }
  cell.advance(dt);
  time += dt;
  ++step;
  if (needs_rebuild()) rebuild();
}

double System::centre_z() const {
  if (walls.present()) return 0.5 * (walls.bottom().z + walls.top().z);
  return 0.5 * cell.lengths.z();
}

void System::add_affine_velocity(const Vec3& rate_change, double shear_change) {
  Particles& p = particles;
  const Vec3 centre(0.5 * cell.lengths.x(), 0.5 * cell.lengths.y(), centre_z());
  for (size_t i = 0; i < p.size(); ++i) {
    if (p.kind[i] != Kind::grain) continue;
    const Vec3 r = p.x[i] - centre;
    p.v[i] += rate_change.cwiseProduct(r);
    p.v[i].x() += shear_change * r.z();
  }
}

double System::volume() const {
  if (walls.present()) return cell.lengths.x() * cell.lengths.y() * walls.gap();
  return cell.volume();
}

double System::grain_volume() const {
  double v = 0.0;
  for (size_t i = 0; i < particles.size(); ++i)
    if (particles.kind[i] == Kind::grain) v += std::pow(particles.radius[i], 3);
  return v * 4.0 / 3.0 * std::numbers::pi;
}

double dashpot_effective_stiffness(double k, double beta) {
  const double s = std::sqrt(1.0 + beta * beta) - beta;
  return k / (s * s);
}

double critical_time_step(const System& s) {
  const Particles& p = s.particles;
  const Material& m = s.material;
  const double kn_eff = dashpot_effective_stiffness(m.kn, m.beta_n);
  const double ks_eff = dashpot_effective_stiffness(m.ks, m.beta_s);
  const bool rolling = m.has_rolling();
  std::vector<double> k_tran(p.size(), 0.0), k_rot(p.size(), 0.0);
  // Touching pairs now, found afresh so that the estimate needs no initialised system.
  std::vector<PairCandidate> touching;
  find_pairs(p.x, p.radius, p.kind, s.cell, 0.0, touching);
  for (const PairCandidate& pc : touching) {
    const uint32_t i = pc.a, j = pc.b;
    const Vec3 d = p.x[j] + s.cell.image_shift(pc.image) - p.x[i];
    const double reach = p.radius[i] + p.radius[j];
    const double dist = d.norm();
    if (dist >= reach) continue;
    const double overlap = reach - dist;
    const double rbar = p.radius[i] * p.radius[j] / reach;
    const double kr = rolling ? m.ks * rbar * rbar : 0.0;
    for (uint32_t b : {i, j}) {
      const double lever = p.radius[b] - 0.5 * overlap;
      k_tran[b] += kn_eff;
      k_rot[b] += ks_eff * lever * lever + kr;
    }
  }
  double dt = std::numeric_limits<double>::infinity();
  for (size_t b = 0; b < p.size(); ++b) {
    if (p.kind[b] != Kind::grain) continue;
    const double r = p.radius[b];
    // A grain with few contacts now may have six soon: never estimate from fewer.
    const double kr_floor = rolling ? m.ks * 0.25 * r * r : 0.0;
    const double kt = std::max(k_tran[b], 6.0 * kn_eff);
    const double kq = std::max(k_rot[b], 6.0 * (ks_eff * r * r + kr_floor));
    const double mass = s.numerics.mass_scale * p.mass[b];
    const double inertia = s.numerics.mass_scale * p.inertia[b];
    dt = std::min({dt, std::sqrt(mass / kt), std::sqrt(inertia / kq)});
  }
  return dt;
}

}  // namespace dem
