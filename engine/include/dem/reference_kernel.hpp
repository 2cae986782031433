#pragma once
// A plain, obviously-correct stepper used only by tests: all pairs by minimum image every step,
// history in an ordered map keyed by (id1, id2, image), positions never wrapped. The fast
// System (Verlet lists, wrapping, slot reductions, threads) is checked against it.
#include <map>
#include <vector>

#include "dem/contacts.hpp"
#include "dem/system.hpp"

namespace dem {

class ReferenceStepper {
 public:
  // Copies the particles, cell, material and numerics of `s` (history is not copied).
  // Requires every periodic length to exceed twice the largest contact distance.
  explicit ReferenceStepper(const System& s);

  void step();  // forces at the current positions, then a leap-frog update
  const std::vector<Vec3>& positions() const { return x_; }
  const std::vector<Vec3>& velocities() const { return v_; }
  const std::vector<Vec3>& forces() const { return f_; }
  const std::vector<Vec3>& torques() const { return t_; }
  const Cell& cell() const { return cell_; }

 private:
  Particles p_;
  Cell cell_;
  Material material_;
  double dt_;
  std::vector<Vec3> x_, v_, w_, f_, t_;
  std::map<ContactKey, ContactHistory> history_;
};

}  // namespace dem
