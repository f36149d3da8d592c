#pragma once
/// \file
/// Registry of bond models; same pattern as contact_models.hpp: one header per model and one
/// alternative in BondModel.

#include "physics/bond/parallel_bond.hpp"
#include "physics/bond/softening_bond.hpp"

#include <variant>

namespace stalkdem::physics
{

using BondModel = std::variant<ParallelBond, SofteningBond>;

} // namespace stalkdem::physics
