#pragma once
/// \file
/// The deck's [[effects]] tables: the effects library's switchable model extensions (see
/// src/physics/effects/ and runs/README.md), each `type` with a `magnitude` whose 0 is the
/// baseline model bit for bit, and the effect's own parameters.

#include "deck/deck_table.hpp"
#include "sim/setup.hpp"

#include <string>
#include <vector>

namespace stalkdem::deck
{

/// Reads [[effects]] into setup.effects (after the particles and [bonding], before [feed]);
/// scales the stalk particles' contact modulus for the moisture effect.
void readEffects(const DeckTable& root, Setup& setup, std::vector<std::string>& notes);

/// "name: summary" of every effect the deck accepts (for `stalkdem effects`).
std::vector<std::string> effectCatalogue();

} // namespace stalkdem::deck
