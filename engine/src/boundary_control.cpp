#include "dem/boundary_control.hpp"

namespace dem {

double shear_height(const System& s) {
  return s.walls.present() ? s.walls.gap() : s.cell.lengths.z();
}

BoundaryRates current_rates(const System& s) {
  BoundaryRates r;
  if (s.walls.present()) {
    const double h = shear_height(s);
    r.normal = Vec3(s.cell.strain_rate.x(), s.cell.strain_rate.y(),
                    (s.walls.top().velocity.z() - s.walls.bottom().velocity.z()) / h);
    r.shear = (s.walls.top().velocity.x() - s.walls.bottom().velocity.x()) / h;
  } else {
    r.normal = s.cell.strain_rate;
    r.shear = s.cell.lees_edwards ? s.cell.shear_rate : 0.0;
  }
  return r;
}

void set_rates(System& s, const BoundaryRates& rates, bool affine) {
  const BoundaryRates before = current_rates(s);
  if (s.walls.present()) {
    const double h = shear_height(s);
    s.cell.strain_rate = Vec3(rates.normal.x(), rates.normal.y(), 0.0);
    const Vec3 half(0.5 * rates.shear * h, 0.0, 0.5 * rates.normal.z() * h);
    s.walls.top().velocity = half;
    s.walls.bottom().velocity = -half;
  } else {
    s.cell.strain_rate = rates.normal;
    if (rates.shear != 0.0) s.cell.lees_edwards = true;
    s.cell.shear_rate = rates.shear;
  }
  if (affine) s.add_affine_velocity(rates.normal - before.normal, rates.shear - before.shear);
}

double shear_displacement(const System& s) {
  if (s.walls.present()) return s.walls.top().displacement.x() - s.walls.bottom().displacement.x();
  return s.cell.shear_offset;
}

double shear_strain(const System& s, double reference_displacement) {
  return (shear_displacement(s) - reference_displacement) / shear_height(s);
}

namespace {

// The springs' part, and the dashpots' where `with_damping`, of the contacts' affine response.
AffineResponse response_of(const System& s, bool with_damping) {
  const Particles& p = s.particles;
  const PairList& pl = s.pairs;
  const Material& m = s.material;
  AffineResponse r;
  AffineStiffness& k = r.stiffness;
  Eigen::Matrix4d& d = r.damping.response;
  const bool damped = with_damping && m.has_dashpots();
  // c_n = 2 beta_n sqrt(k_n m_c) and c_s = 2 beta_s sqrt(k_s m_c), as the law has them.
  const double normal = 2.0 * m.beta_n * std::sqrt(m.kn);
  const double shear = 2.0 * m.beta_s * std::sqrt(m.ks);
  for (size_t c = 0; c < pl.size(); ++c) {
    if (!pl.active(c)) continue;
    const Vec3 l = p.x[pl.p2[c]] + s.cell.image_shift(pl.image[c]) - p.x[pl.p1[c]];
    const Vec3 n = l.normalized();
    k.normal += m.kn * l.cwiseProduct(n).cwiseAbs2();
    // A shear dgamma moves the ends apart by dgamma l_z along x: dF_n = k_n dgamma l_z n_x,
    // whose x part k_n dgamma l_z n_x^2 on the branch's l_z adds k_n (l_z n_x)^2 dgamma to
    // V sigma_xz.
    k.shear_zx += m.kn * (l.z() * n.x()) * (l.z() * n.x());
    if (!damped) continue;
    const double sqrt_mass = pl.constants.sqrt_effective_mass[c];
    const double cn = normal * sqrt_mass, cs = shear * sqrt_mass;
    for (int j = 0; j < 4; ++j) {
      // The affine field's relative velocity across the branch per unit rate j.
      Vec3 v = Vec3::Zero();
      if (j < 3)
        v[j] = l[j];
      else
        v.x() = l.z();
      const double vn = n.dot(v);
      const Vec3 f = cn * vn * n + cs * (v - vn * n);
      // The force resists the motion: compression-positive stress falls as the rate rises.
      for (int i = 0; i < 3; ++i) d(i, j) -= f[i] * l[i];
      d(3, j) -= 0.5 * (f.x() * l.z() + f.z() * l.x());
    }
  }
  const double v = s.volume();
  k.normal /= v;
  k.shear_zx /= v;
  d /= v;
  return r;
}

}  // namespace

AffineStiffness affine_stiffness(const System& s) {
  return response_of(s, false).stiffness;
}

AffineDamping affine_damping(const System& s) {
  return response_of(s, true).damping;
}

AffineResponse affine_response(const System& s) {
  return response_of(s, true);
}

}  // namespace dem
