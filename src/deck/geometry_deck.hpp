#pragma once
/// \file
/// Geometry decks (runs/geometry/fixtures.toml): one TOML table per fixture ([impact_tester],
/// [bending], [compression], [crusher]) whose keys are the generator parameters of
/// mesh_io/fixtures.hpp. Lengths are deck lengths (a number in metres or a string such as
/// "60 mm"); a missing key takes the generator's default. Errors name file:line and the
/// dotted key (InputError), like every other deck.

#include "mesh_io/fixtures.hpp"

#include <filesystem>
#include <string>
#include <vector>

namespace stalkdem::deck
{

/// The fixture tables a geometry deck may hold, in the order they are generated.
const std::vector<std::string>& geometryFixtureNames();

/// Parses and validates the deck, then builds the fixtures it lists (in the order of
/// geometryFixtureNames()); `only` (fixture names) restricts what is built; a name not in the
/// deck is an InputError. `name` stands for the file in messages.
std::vector<mesh::FixtureSet> parseGeometryDeck(const std::string& text, const std::string& name,
                                                const std::vector<std::string>& only = {});

/// Same from a file.
std::vector<mesh::FixtureSet> loadGeometryDeck(const std::filesystem::path& file,
                                               const std::vector<std::string>& only = {});

} // namespace stalkdem::deck
