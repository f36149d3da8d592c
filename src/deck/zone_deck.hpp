#pragma once
/// \file
/// Deck tables for material that enters and leaves the domain and for crossing counts:
/// [feed] (feed rollers that carry particles rigidly until a release plane), [outflow]
/// (particles past a plane are retired) and [[planes]] (crossing monitors).

#include "deck/deck_table.hpp"
#include "sim/setup.hpp"

namespace stalkdem::deck
{

/// Reads [feed], [outflow] and [[planes]]; marks the held particles (after [[motion]]).
void readZones(const DeckTable& root, Setup& setup);

} // namespace stalkdem::deck
