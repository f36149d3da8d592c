#pragma once
/// \file
/// [[bodies]] deck tables: rigid bodies made of STL meshes, with their motion.

#include "deck/deck_table.hpp"
#include "sim/setup.hpp"

#include <filesystem>
#include <map>
#include <string>

namespace stalkdem::deck
{

/// Appends one BodySpec per [[bodies]] table; STL paths are relative to `base_dir`.
void readBodies(const DeckTable& root, Setup& setup,
                const std::map<std::string, int>& material_index,
                const std::filesystem::path& base_dir);

} // namespace stalkdem::deck
