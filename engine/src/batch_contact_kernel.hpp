#pragma once
// The contact law of contact_law.hpp evaluated on a batch of touching pairs at once, lane by
// lane in short vectors (GCC vector extensions: AVX where the build allows it, else SSE2
// pairs). Every lane does the operations of the scalar law in IEEE arithmetic with no
// reassociation, except that products added to something are fused (fma: one rounding, so
// a result may differ from the scalar law's in the last bit). The fusing is written out, not
// left to the compiler, so a pair's result does not depend on which batch or lane it lands
// in: the thread count, the vector width and the build never change the bits.
#include <immintrin.h>

#include <cmath>
#include <cstdint>

#include "dem/contact_law.hpp"

namespace dem::batch {

// The widest vector the build targets; the width never changes a result, only the speed.
#if defined(__AVX512F__)
constexpr int lanes = 8;
#elif defined(__AVX__)
constexpr int lanes = 4;
#else
constexpr int lanes = 2;
#endif
typedef double vd __attribute__((vector_size(lanes * sizeof(double))));
typedef int64_t vm __attribute__((vector_size(lanes * sizeof(int64_t))));

DEM_INLINE vd splat(double a) {
  return vd{} + a;
}
DEM_INLINE vd select(vm m, vd a, vd b) {
  return m ? a : b;
}
// True when no lane of the mask is set.
DEM_INLINE bool none(vm m) {
  int64_t any = 0;
  for (int l = 0; l < lanes; ++l) any |= m[l];
  return any == 0;
}
DEM_INLINE vd vsqrt(vd a) {
#if defined(__AVX512F__)
  return __builtin_ia32_sqrtpd512_mask(a, a, -1, 4);
#elif defined(__AVX__)
  return __builtin_ia32_sqrtpd256(a);
#elif defined(__SSE2__)
  return __builtin_ia32_sqrtpd(a);
#else
  vd r;
  for (int l = 0; l < lanes; ++l) r[l] = __builtin_sqrt(a[l]);
  return r;
#endif
}
DEM_INLINE vd vmin(vd a, vd b) {
  return a < b ? a : b;
}
// a * b + c rounded once: the FMA unit where the build has one, else the C library's
// correctly rounded fma, which gives the same bits (slowly).
DEM_INLINE vd fma(vd a, vd b, vd c) {
#if defined(__AVX512F__)
  return _mm512_fmadd_pd(a, b, c);
#elif defined(__FMA__) && defined(__AVX__)
  return _mm256_fmadd_pd(a, b, c);
#else
  vd r;
  for (int l = 0; l < lanes; ++l) r[l] = std::fma(a[l], b[l], c[l]);
  return r;
#endif
}

struct V3 {
  vd x, y, z;
};
DEM_INLINE V3 operator+(const V3& a, const V3& b) {
  return {a.x + b.x, a.y + b.y, a.z + b.z};
}
DEM_INLINE V3 operator-(const V3& a, const V3& b) {
  return {a.x - b.x, a.y - b.y, a.z - b.z};
}
DEM_INLINE V3 operator*(const V3& a, vd s) {
  return {a.x * s, a.y * s, a.z * s};
}
DEM_INLINE V3 operator*(vd s, const V3& a) {
  return {s * a.x, s * a.y, s * a.z};
}
DEM_INLINE V3 operator-(const V3& a) {
  return {-a.x, -a.y, -a.z};
}
// a * s + c, component by component, rounded once each.
DEM_INLINE V3 fma(const V3& a, vd s, const V3& c) {
  return {fma(a.x, s, c.x), fma(a.y, s, c.y), fma(a.z, s, c.z)};
}
DEM_INLINE vd dot(const V3& a, const V3& b) {
  return fma(a.z, b.z, fma(a.y, b.y, a.x * b.x));
}
DEM_INLINE V3 cross(const V3& a, const V3& b) {
  return {fma(a.y, b.z, -(a.z * b.y)), fma(a.z, b.x, -(a.x * b.z)), fma(a.x, b.y, -(a.y * b.x))};
}
DEM_INLINE V3 select(vm m, const V3& a, const V3& b) {
  return {m ? a.x : b.x, m ? a.y : b.y, m ? a.z : b.z};
}
DEM_INLINE V3 zero3() {
  return {vd{}, vd{}, vd{}};
}

// One batch, gathered lane by lane: lane l is a touching pair.
struct Input {
  V3 x1, v1, w1, x2, v2, w2;  // particle 2 seen through its image
  vd r1, r2, sqrt_mass, rbar;
  V3 shear_force, rolling_moment, old_normal;  // stored history
  vd own_momentum;                             // stored history (damped laws)
  vm active;                                   // history was active
  vm touch;                                    // overlapping now
};

struct Output {
  V3 force, moment1, moment2, shear_force, rolling_moment, normal;
  vd normal_spring, own_momentum;
  vm slip, rolling_slip;
  vm released;  // apart now after touching, with a release impulse in `force`
  vd slip_heat, rolling_heat, damping_heat;  // J (Track only)
  // Track with dashpots: the dashpots' force on particle 2 (N; 1 gets minus it) and its moments
  // on each particle (N m), which the ledger's centred-velocity term needs (System).
  V3 damp_force, damp_moment1, damp_moment2;
};

// The law's constants as a batch kernel needs them.
struct Coefficients {
  double kn, ks, mu, mu_r;
  double normal_damping = 0.0, shear_damping = 0.0;  // 2 beta sqrt(k)
  bool no_tension = false, slip_cut = false;
};

template <class Law>
Coefficients coefficients(const Law& law) {
  Coefficients c{law.normal.kn, law.shear.ks, law.shear.mu, 0.0};
  if constexpr (Law::has_rolling) c.mu_r = law.rolling.mu_r;
  if constexpr (Law::has_dashpots) {
    c.normal_damping = law.normal_damping.coefficient;
    c.shear_damping = law.shear_damping.coefficient;
    c.no_tension = law.normal_damping.no_tension;
    c.slip_cut = law.shear_damping.slip_cut;
  }
  return c;
}

// FrameTransport::apply, lane-wise.
struct Transport {
  V3 n, axis;
  vd cos_tilt, axis_scale, cos_twirl, sin_twirl;
  vm tilt;
  DEM_INLINE Transport(const V3& n_old, const V3& n_new, vd phi) : n(n_new) {
    cos_tilt = dot(n_old, n_new);
    axis = cross(n_old, n_new);
    tilt = cos_tilt > splat(-0.999999);
    axis_scale = select(tilt, splat(1.0) / (splat(1.0) + cos_tilt), vd{});
    const vd t = splat(0.5) * phi;
    const vd inv = splat(1.0) / fma(t, t, splat(1.0));
    cos_twirl = fma(-t, t, splat(1.0)) * inv;
    sin_twirl = splat(2.0) * t * inv;
  }
  DEM_INLINE V3 apply(const V3& v) const {
    V3 r = select(tilt, fma(axis, dot(axis, v) * axis_scale, fma(v, cos_tilt, cross(axis, v))), v);
    r = fma(n, dot(n, r) * (splat(1.0) - cos_twirl), fma(cross(n, r), sin_twirl, r * cos_twirl));
    return fma(n, -dot(n, r), r);
  }
};

// Slider of slide_onto_limit, lane-wise.
template <bool Track>
DEM_INLINE V3 slide(const V3& value, const V3& trial, vd limit, vd stiffness, vm& sliding,
                    vd& heat) {
  const vd trial2 = dot(trial, trial);
  sliding = trial2 > limit * limit;
  const vd mag = vsqrt(trial2);
  const vd scale = select(sliding, select(mag > vd{}, limit / mag, vd{}), splat(1.0));
  const V3 capped = select(sliding, trial * scale, trial);
  if constexpr (Track)
    heat = select(sliding,
                  splat(0.5) * (splat(1.0) - scale) * dot(value + capped, trial) / stiffness, vd{});
  return capped;
}

// ContactLaw::evaluate plus contact_kinematics and contact_moments, for touching pairs.
template <bool Rolling, bool Dashpots, bool Track>
DEM_INLINE void evaluate(const Coefficients& k, double dt_s, const Input& in, Output& out) {
  const vd one = splat(1.0), half = splat(0.5), dt = splat(dt_s);
  const V3 d = in.x2 - in.x1;
  const vd reach = in.r1 + in.r2;
  const vd dist = vsqrt(dot(d, d));
  const V3 n = d * (one / dist);
  const vd overlap = reach - dist;
  const vd l1 = fma(-half, overlap, in.r1);
  const vd l2 = fma(-half, overlap, in.r2);
  const V3 u1 = fma(cross(in.w1, n), l1, in.v1);
  const V3 u2 = fma(cross(in.w2, n), -l2, in.v2);
  const V3 du = u2 - u1;
  const vd normal_rate = dot(du, n);
  const V3 shear_velocity = fma(n, -normal_rate, du);
  const V3 dw = in.w2 - in.w1;
  const V3 bend_rate = fma(n, -dot(dw, n), dw);
  const vd mean_spin = half * dot(in.w1 + in.w2, n);

  const vd dn = normal_rate * dt;
  // New contacts and released ones, rare in a batch: their divisions only where there is one.
  // The step boundary (ContactLaw::boundary_spring): a contact that began within this step,
  // or one that ended within it (apart now, active last step).
  const vm fresh = in.touch & ~in.active;
  const vm released = ~in.touch & in.active & (dn > vd{}) & (-overlap <= dn);
  vd activation = one, fn_boundary{}, fn_boundary_damp{};  // the boundary's spring, dashpot
  vm began{};
  // Where the batch has none, the masks below that only such lanes need are skipped: the
  // other lanes' results are the same bits either way.
  const bool boundary_batch = !none(fresh | released);
  if (boundary_batch) {
    activation = select(fresh & (dn < vd{}), vmin(one, overlap / -dn), one);
    began = fresh & (dn < vd{}) & (overlap <= -dn);
    const vm boundary = began | released;
    const vd delta_half = fma(half, dn, overlap);
    const vd speed_dt = select(boundary, select(began, -dn, dn), one);
    fn_boundary = select(boundary, half * splat(k.kn) * delta_half * delta_half / speed_dt, vd{});
    if constexpr (Dashpots) {
      const vd c = splat(k.normal_damping) * in.sqrt_mass;
      fn_boundary_damp = select(boundary, select(began, c, -c) * delta_half / dt, vd{});
    }
  }
  const Transport transport(in.old_normal, n, mean_spin * dt);
  const V3 fs_old = select(in.active, transport.apply(in.shear_force), zero3());
  const vd fn_spring = splat(k.kn) * overlap;
  vd slip_heat{}, rolling_heat{};
  out.shear_force =
      slide<Track>(fs_old, fma(shear_velocity * (activation * dt), -splat(k.ks), fs_old),
                   splat(k.mu) * fn_spring, splat(k.ks), out.slip, slip_heat);
  if constexpr (Rolling) {
    const V3 mr_old = select(in.active, transport.apply(in.rolling_moment), zero3());
    const vd kr = splat(k.ks) * in.rbar * in.rbar;
    out.rolling_moment =
        slide<Track>(mr_old, fma(bend_rate * dt, -kr, mr_old), splat(k.mu_r) * in.rbar * fn_spring,
                     kr, out.rolling_slip, rolling_heat);
  } else {
    out.rolling_moment = zero3();
    out.rolling_slip = vm{};
  }
  vd fn_damp{}, centred{};
  V3 fs_damp = zero3();
  // A released lane carries only its boundary impulse: no spring force, no shear or rolling.
  vd fn_known = fn_spring;
  if (boundary_batch) fn_known = select(in.touch, fn_spring, vd{}) + fn_boundary;
  if constexpr (Dashpots) {
    const vd c = splat(k.normal_damping) * in.sqrt_mass;
    const vd momentum = in.sqrt_mass * in.sqrt_mass * normal_rate;
    vd own = in.own_momentum;
    if (boundary_batch) {
      if (k.no_tension)
        fn_boundary_damp =
            select(released & (fn_known + fn_boundary_damp < vd{}), -fn_known, fn_boundary_damp);
      fn_known = fn_known + fn_boundary_damp;
      // NormalDashpot::centred_rate; a new contact that is not an impact is taken as held.
      const vd held = fma(dt, fma(-c, normal_rate, fn_spring), momentum);
      own = select(in.active, in.own_momentum, select(began, momentum, held));
    }
    centred = fma(half * dt, fn_known, fma(half, momentum - own, momentum)) /
              (in.sqrt_mass * fma(half * dt, splat(k.normal_damping), in.sqrt_mass));
    fn_damp = -c * centred;
    if (boundary_batch) fn_damp = select(in.touch, fn_damp, vd{});
    if (k.no_tension) fn_damp = select(fn_known + fn_damp < vd{}, -fn_known, fn_damp);
    out.own_momentum = select(in.touch, fma(dt, fn_known + fn_damp, momentum), vd{});
    fs_damp = (-splat(k.shear_damping) * in.sqrt_mass) * shear_velocity;
    if (k.slip_cut) fs_damp = select(out.slip, zero3(), fs_damp);
  } else {
    out.own_momentum = vd{};
  }
  out.released = released;
  if (boundary_batch) {
    out.shear_force = select(in.touch, out.shear_force, zero3());
    out.rolling_moment = select(in.touch, out.rolling_moment, zero3());
    fs_damp = select(in.touch, fs_damp, zero3());
    slip_heat = select(in.touch, slip_heat, vd{});
    rolling_heat = select(in.touch, rolling_heat, vd{});
  }
  if constexpr (Track) {
    out.slip_heat = slip_heat;
    out.rolling_heat = rolling_heat;
    // The dashpots' work at the velocities the force was computed from (half a step old);
    // System adds the rest of the step's half (ContactLaw::evaluate).
    out.damping_heat =
        Dashpots ? -fma(fn_damp + fn_boundary_damp, normal_rate, dot(fs_damp, shear_velocity)) * dt
                 : vd{};
    if constexpr (Dashpots) {
      out.damp_force = fma(n, fn_damp + fn_boundary_damp, fs_damp);
      const V3 qd = cross(n, fs_damp);
      out.damp_moment1 = qd * -l1;
      out.damp_moment2 = qd * -l2;
    }
  }
  out.normal = n;
  out.normal_spring = fn_spring;
  out.force = fma(n, fn_known + fn_damp, out.shear_force) + fs_damp;
  const V3 q = cross(n, out.force);
  out.moment1 = fma(q, -l1, -out.rolling_moment);
  out.moment2 = fma(q, -l2, out.rolling_moment);
}

}  // namespace dem::batch
