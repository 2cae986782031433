#include "dem/stability_guard.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>

#include "dem/measure.hpp"

namespace dem {

namespace {

bool finite(const Vec3& v) {
  return std::isfinite(v.x()) && std::isfinite(v.y()) && std::isfinite(v.z());
}

// The first non-finite component, for the message: NaN and +-inf tell different stories.
double first_non_finite(const Vec3& v) {
  for (int a = 0; a < 3; ++a)
    if (!std::isfinite(v[a])) return v[a];
  return v.x();
}

std::string particle_name(const Particles& p, size_t i) {
  return (p.kind[i] == Kind::grain ? "grain " : "wall pebble ") + std::to_string(p.id[i]);
}

std::string number_text(double x) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.6g", x);
  return buf;
}

GuardTrip trip(const System& s, std::string where, std::string quantity, double value,
               double limit = std::numeric_limits<double>::quiet_NaN()) {
  GuardTrip t;
  t.step = s.step;
  t.where = std::move(where);
  t.quantity = std::move(quantity);
  t.value = value;
  t.limit = limit;
  return t;
}

std::optional<GuardTrip> check_finite(const System& s) {
  const Particles& p = s.particles;
  // Quantity by quantity over all particles: a NaN spreads from the state (x, v, w) into the
  // forces of every neighbour within one evaluation, so the state arrays name its source.
  const struct {
    const std::vector<Vec3>* values;
    const char* quantity;
  } arrays[] = {{&p.x, "non-finite position"},
                {&p.v, "non-finite velocity"},
                {&p.w, "non-finite angular velocity"},
                {&p.force, "non-finite force"},
                {&p.torque, "non-finite torque"}};
  for (const auto& a : arrays) {
    const std::vector<Vec3>& values = *a.values;
    for (size_t i = 0; i < values.size(); ++i)
      if (!finite(values[i]))
        return trip(s, particle_name(p, i), a.quantity, first_non_finite(values[i]));
  }
  if (!finite(s.cell.lengths) || !std::isfinite(s.cell.shear_offset))
    return trip(s, "cell", "non-finite size",
                finite(s.cell.lengths) ? s.cell.shear_offset : first_non_finite(s.cell.lengths));
  for (size_t w = 0; w < s.walls.list.size(); ++w) {
    const Wall& wall = s.walls.list[w];
    if (!std::isfinite(wall.z) || !finite(wall.velocity) || !finite(wall.force_on_wall)) {
      const char* name = !s.walls.present() ? "wall" : w == 0 ? "bottom wall" : "top wall";
      return trip(s, name, "non-finite position, velocity or force",
                  !std::isfinite(wall.z)   ? wall.z
                  : !finite(wall.velocity) ? first_non_finite(wall.velocity)
                                           : first_non_finite(wall.force_on_wall));
    }
  }
  return std::nullopt;
}

std::optional<GuardTrip> check_overlaps(const System& s, const GuardLimits& limits) {
  const Particles& p = s.particles;
  const PairList& pl = s.pairs;
  // The largest overlap is reported, not the first found: it is the contact that blew up.
  double worst = limits.max_overlap_fraction;
  size_t worst_pair = pl.size();
  for (size_t c = 0; c < pl.size(); ++c) {
    if (!pl.active(c)) continue;
    const uint32_t i = pl.p1[c], j = pl.p2[c];
    const double overlap = pl.normal_spring[c] / s.material.kn;  // m
    const double ratio = overlap / std::min(p.radius[i], p.radius[j]);
    if (ratio > worst || !std::isfinite(ratio)) {
      worst = ratio;
      worst_pair = c;
      if (!std::isfinite(ratio)) break;
    }
  }
  if (worst_pair == pl.size()) return std::nullopt;
  const uint32_t i = pl.p1[worst_pair], j = pl.p2[worst_pair];
  GuardTrip t = trip(s, "contact " + std::to_string(p.id[i]) + "-" + std::to_string(p.id[j]),
                     "overlap / smaller radius", worst, limits.max_overlap_fraction);
  t.detail = particle_name(p, i) + " and " + particle_name(p, j) + ", overlap " +
             number_text(pl.normal_spring[worst_pair] / s.material.kn) + " m";
  return t;
}

std::optional<GuardTrip> check_positions(const System& s) {
  const Particles& p = s.particles;
  const bool walls = s.walls.present();
  const double bottom = walls ? s.walls.bottom().z : 0.0;
  const double top = walls ? s.walls.top().z : 0.0;
  static const char* axis_name[3] = {"x", "y", "z"};
  for (size_t i = 0; i < p.size(); ++i) {
    if (p.kind[i] != Kind::grain) continue;
    const Vec3& x = p.x[i];
    // Below the pebble-centre plane of the bottom wall (or above the top one's) a grain has
    // passed through the wall: no contact can push it back.
    if (walls && x.z() < bottom)
      return trip(s, particle_name(p, i), "height z below the bottom wall (m)", x.z(), bottom);
    if (walls && x.z() > top)
      return trip(s, particle_name(p, i), "height z above the top wall (m)", x.z(), top);
    // Positions are wrapped at every neighbour rebuild and move less than the skin in between:
    // a grain a whole cell length outside has outrun the neighbour list.
    for (int a = 0; a < 3; ++a) {
      if (!s.cell.periodic[a]) continue;
      const double length = s.cell.lengths[a];
      if (x[a] < -length)
        return trip(s, particle_name(p, i),
                    std::string("position ") + axis_name[a] + " far outside the cell (m)", x[a],
                    -length);
      if (x[a] > 2.0 * length)
        return trip(s, particle_name(p, i),
                    std::string("position ") + axis_name[a] + " far outside the cell (m)", x[a],
                    2.0 * length);
    }
  }
  return std::nullopt;
}

bool boundaries_moved(const System& s, const EnergyBaseline& baseline) {
  if (s.cell.lengths != baseline.cell_lengths || s.cell.shear_offset != baseline.shear_offset)
    return true;
  if (baseline.wall_displacement.size() != s.walls.list.size()) return true;
  for (size_t w = 0; w < s.walls.list.size(); ++w)
    if (s.walls.list[w].displacement != baseline.wall_displacement[w]) return true;
  return false;
}

std::optional<GuardTrip> check_energy(const System& s, const GuardLimits& limits,
                                      const EnergyBaseline& baseline) {
  const double work = s.energy.boundary_work - baseline.ledger.boundary_work;
  // Boundaries that moved without a joule booked: the ledger is not kept (or nothing touches
  // the boundaries, and then there is nothing to gain from judging the balance either).
  if (work == 0.0 && boundaries_moved(s, baseline)) return std::nullopt;
  const MechanicalEnergy now = mechanical_energy(s);
  const double dissipated = s.energy.dissipated() - baseline.ledger.dissipated();
  const double created =
      now.kinetic + now.strain - baseline.kinetic_plus_strain - work + dissipated;  // J
  // A floor far below any grain's energy, only so that a scene with no energy at all divides.
  constexpr double tiny = 1e-300;  // J
  const double scale =
      std::max({baseline.kinetic_plus_strain + std::abs(work), now.strain, tiny});  // J
  const double ratio = created / scale;
  if (ratio <= limits.max_energy_creation) return std::nullopt;
  GuardTrip t =
      trip(s, "energy balance", "energy created / energy scale", ratio, limits.max_energy_creation);
  t.detail = "created " + number_text(created) + " J of scale " + number_text(scale) +
             " J (kinetic " + number_text(now.kinetic) + " J, strain " + number_text(now.strain) +
             " J, at start " + number_text(baseline.kinetic_plus_strain) + " J, boundary work " +
             number_text(work) + " J, dissipated " + number_text(dissipated) + " J)";
  return t;
}

}  // namespace

std::string GuardTrip::message() const {
  std::string out =
      "step " + std::to_string(step) + ": " + where + ": " + quantity + " = " + number_text(value) +
      (std::isnan(limit) ? " (limit: finite)" : " (limit " + number_text(limit) + ")");
  if (!detail.empty()) out += "; " + detail;
  return out;
}

EnergyBaseline energy_baseline(const System& s) {
  EnergyBaseline b;
  const MechanicalEnergy e = mechanical_energy(s);
  b.kinetic_plus_strain = e.kinetic + e.strain;
  b.ledger = s.energy;
  b.cell_lengths = s.cell.lengths;
  b.shear_offset = s.cell.shear_offset;
  for (const Wall& w : s.walls.list) b.wall_displacement.push_back(w.displacement);
  return b;
}

std::optional<GuardTrip> check_stability(const System& s, const GuardLimits& limits,
                                         const EnergyBaseline& baseline) {
  if (auto t = check_finite(s)) return t;
  if (auto t = check_overlaps(s, limits)) return t;
  if (auto t = check_positions(s)) return t;
  return check_energy(s, limits, baseline);
}

}  // namespace dem
