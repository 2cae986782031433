#pragma once
// Cumulative energy bookkeeping of a run (J). With E = kinetic + strain energy,
//   E(t) - E(0) = boundary_work - slip - rolling_slip - damping
// up to the integration error; the closure error of that balance is an accuracy gauge and
// its gross violation (energy created) marks an unstable integration.
namespace dem {

struct EnergyLedger {
  double boundary_work = 0.0;  // J, work done on the grains by the walls and the periodic cell
  double slip = 0.0;           // J, dissipated by the Coulomb sliders
  double rolling_slip = 0.0;   // J, dissipated by the rolling sliders
  double damping = 0.0;        // J, dissipated by the normal and shear dashpots

  double dissipated() const { return slip + rolling_slip + damping; }
};

}  // namespace dem
