#pragma once
// A checkpoint's lineage of sampled series as one CSV table (dem-series, the analysis scripts'
// input).
#include <string>
#include <vector>

#include "dem/pipeline/formats/checkpoint.hpp"

namespace dem::pipeline {

// Every series of the lineage, oldest first, as one CSV text: columns `stage` (the series
// name) and `segment` (its index in the lineage, as names can repeat), then the union of the
// series' own columns in the order first seen (series_recorder.cpp: step, time, strain_zx,
// ...). A column a series lacks is left empty; numbers are written with %.17g so that they read
// back exactly. Throws std::invalid_argument for a row whose length differs from its series'
// column count.
std::string lineage_series_csv(const std::vector<CheckpointExtras::Series>& series);

}  // namespace dem::pipeline
