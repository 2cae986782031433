#pragma once
// What the analysis tools take out of a loaded checkpoint: the lineage's sampled series as one
// table, and the active grain-grain contacts with their normals and normal forces.
#include <string>
#include <vector>

#include <Eigen/Core>

#include "dem/pipeline/checkpoint.hpp"
#include "dem/system.hpp"

namespace dem::analysis {

// Every series of the lineage, oldest first, as one CSV text: columns `stage` (the series
// name) and `segment` (its index in the lineage, as names can repeat), then the union of the
// series' own columns in the order first seen (series_recorder.cpp: step, time, strain_zx,
// ...). A column a series lacks is left empty; numbers are written with %.17g so that they read
// back exactly. Throws std::invalid_argument for a row whose length differs from its series'
// column count.
std::string lineage_series_csv(const std::vector<dem::pipeline::CheckpointExtras::Series>& series);

struct GrainContacts {
  std::vector<Eigen::Vector3d> normals;  // unit, from particle 1 to particle 2
  std::vector<double> normal_forces;     // N, linear normal force F_n^l (> 0)
  size_t grains = 0;
};

// The active grain-grain contacts that carry load (F_n^l > 0, as dem::measure counts them),
// after computing the forces of the current step on a copy: compute_forces() advances the
// contact springs, and the loaded state must stay exactly as read.
GrainContacts grain_contacts(const dem::System& loaded);

}  // namespace dem::analysis
