#pragma once
// The measures of one closed stress-strain loop of a strain-controlled cycle: the secant shear
// modulus and the equivalent damping ratio that resonant-column and cyclic simple-shear tests
// report (Kokusho 1980; Ishihara 1996, ch. 3).
#include <cstddef>
#include <vector>

namespace dem::pipeline {

struct LoopMeasures {
  double strain_min = 0, strain_max = 0;  // engineering gamma_zx over the loop
  double tau_min = 0, tau_max = 0;        // detrended tau_zx over the loop (Pa)
  double secant_modulus_pa = 0;           // G = (tau_max - tau_min) / (gamma_max - gamma_min)
  double dissipated_work_j_per_m3 = 0;    // loop area: the integral of detrended tau d(gamma)
  // h = dW / (4 pi W) with W = tau_a gamma_a / 2, tau_a and gamma_a the half ranges; a
  // negative loop area (noise of a nearly elastic loop) gives a negative h, left as measured.
  double damping_ratio = 0;
  // tau at the loop's end minus tau at its start (Pa). A specimen still relaxing drifts; the
  // drift, taken as linear in time, is removed from tau before the measures, since a drift of
  // 2 pi h tau_a per cycle would read as a damping ratio h and widen the range of tau.
  double tau_drift_pa = 0;
  size_t points = 0;
};

// Collects the (time, gamma, tau) points of a strain path. close() measures the points since
// the last close, integrating by the trapezoid rule, and starts the next loop at the last
// point, so that consecutive loops share their end points.
class HysteresisLoop {
 public:
  void add(double time_s, double strain, double tau_pa);
  LoopMeasures close();
  size_t points() const { return time_.size(); }

 private:
  std::vector<double> time_, strain_, tau_;
};

}  // namespace dem::pipeline
