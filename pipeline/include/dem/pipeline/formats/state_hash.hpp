#pragma once
// The state hash: SHA-256 over a canonical byte stream of the dynamic state, so that two runs
// (or a run and its restart) can be compared bit for bit without comparing files.
#include <string>
#include <vector>

#include "dem/system.hpp"

namespace dem::pipeline {

// Hex SHA-256 of the canonical stream of `system`, with the contact histories taken from
// System::stored_contacts().
std::string state_hash(const dem::System& system);

// The same stream with the contact histories given explicitly: for a state whose pair list is
// not built yet (a checkpoint being read, before System::restore). Equals state_hash(system)
// when `contacts` == system.stored_contacts().
std::string state_hash(const dem::System& system, const std::vector<dem::StoredContact>& contacts);

}  // namespace dem::pipeline
