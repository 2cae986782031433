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
        const ContactKey key{p_.id[i], p_.id[j], k};
        const auto known = history_.find(key);
        const bool was_active = known != history_.end() && known->second.active;
        if ((x2 - x_[i]).squaredNorm() >= std::pow(p_.radius[i] + p_.radius[j], 2) && !was_active)
          continue;
        ContactKinematics kin{Vec3::Zero(), 0.0, 0.0, Vec3::Zero(), Vec3::Zero(),
                              0.0,          0.0, 0.0, dt_};
        double l1, l2;
        ContactHistory h;
        if (known != history_.end()) h = known->second;
        if (!contact_kinematics({x_[i], v_[i], w_[i], p_.radius[i], p_.inv_mass[i]},
                                {x2, v2, w_[j], p_.radius[j], p_.inv_mass[j]}, dt_, kin, l1, l2)) {
          // Apart after touching: the release impulse along n (no moment), no history kept.
          const Vec3 f = law.release(kin, h);
          f_[i] -= f;
          f_[j] += f;
          continue;
        }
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
