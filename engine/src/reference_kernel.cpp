#include "dem/reference_kernel.hpp"

#include <cmath>

#include "dem/contact_kinematics.hpp"

namespace dem {

ReferenceStepper::ReferenceStepper(const System& s)
    : p_(s.particles), cell_(s.cell), material_(s.material), dt_(s.numerics.dt) {
  x_ = p_.x;
  v_ = p_.v;
  w_ = p_.w;
}

void ReferenceStepper::step() {
  const size_t n = x_.size();
  f_.assign(n, Vec3::Zero());
  t_.assign(n, Vec3::Zero());
  std::map<ContactKey, ContactHistory> next;
  with_law(material_, [&](const auto& law) {
    for (size_t a = 0; a < n; ++a) {
      for (size_t b = a + 1; b < n; ++b) {
        if (p_.kind[a] == Kind::wall && p_.kind[b] == Kind::wall) continue;
        // Orient by stable id, as the contact convention requires.
        size_t i = a, j = b;
        if (p_.id[i] > p_.id[j]) std::swap(i, j);
        Vec3 d = x_[j] - x_[i];
        Image k = Image::Zero();
        if (cell_.periodic[2]) {
          k.z() = -static_cast<int>(std::round(d.z() / cell_.lengths.z()));
          d += cell_.image_shift(Image(0, 0, k.z()));
        }
        if (cell_.periodic[1]) k.y() = -static_cast<int>(std::round(d.y() / cell_.lengths.y()));
        if (cell_.periodic[0]) k.x() = -static_cast<int>(std::round(d.x() / cell_.lengths.x()));
        const Vec3 x2 = x_[j] + cell_.image_shift(k);
        const Vec3 v2 = v_[j] + cell_.image_velocity(k);
        ContactKinematics kin;
        double l1, l2;
        if (!contact_kinematics({x_[i], v_[i], w_[i], p_.radius[i], p_.inv_mass[i]},
                                {x2, v2, w_[j], p_.radius[j], p_.inv_mass[j]}, dt_, kin, l1, l2))
          continue;
        const ContactKey key{p_.id[i], p_.id[j], k};
        ContactHistory h;
        if (auto it = history_.find(key); it != history_.end()) h = it->second;
        const ContactResult r = law.evaluate(kin, h);
        Vec3 m1, m2;
        contact_moments(kin.normal, l1, l2, r.force, r.rolling_moment, m1, m2);
        f_[i] -= r.force;
        f_[j] += r.force;
        t_[i] += m1;
        t_[j] += m2;
        next.emplace(key, h);
      }
    }
  });
  history_ = std::move(next);
  for (size_t i = 0; i < n; ++i) {
    if (p_.kind[i] == Kind::grain) {
      v_[i] += f_[i] * (p_.inv_mass[i] * dt_);
      w_[i] += t_[i] * (p_.inv_inertia[i] * dt_);
    }
    x_[i] += v_[i] * dt_;
  }
  cell_.advance(dt_);
}

}  // namespace dem
