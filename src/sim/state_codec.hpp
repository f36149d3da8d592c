#pragma once
/// \file
/// SimulationState to and from bytes, and the merge of the partial states of several ranks.
/// The communication layer moves particles, bonds and contact springs between ranks as packed
/// partial states (migration, ghosts, checkpoint gathering); nothing here knows about MPI.
///
/// Every per-particle and per-bond array is listed once, in ParticleStore::fields() and
/// BondStore::fields(), so a field added there is packed, sent and checkpointed without any
/// change here.

#include "sim/state.hpp"

#include <cstddef>
#include <span>
#include <vector>

namespace stalkdem::codec
{

using Bytes = std::vector<std::byte>;

/// Appends the state to `out`.
void pack(const SimulationState& s, Bytes& out);
/// Reads one state packed by pack() from `in` at `offset`, advancing it. Throws
/// std::runtime_error when the bytes end early.
SimulationState unpack(std::span<const std::byte> in, std::size_t& offset);

/// Appends particles `rows` of `p` (every field) to `out`.
void packParticles(const ParticleStore& p, std::span<const std::size_t> rows, Bytes& out);
/// Appends the particles packed by packParticles() to `into` (as owned rows: the caller sets
/// n_owned).
void unpackParticles(std::span<const std::byte> in, std::size_t& offset, ParticleStore& into);

/// Appends rows `rows` of `from` to `into` (every field).
void appendParticles(ParticleStore& into, const ParticleStore& from,
                     std::span<const std::size_t> rows);
void appendBonds(BondStore& into, const BondStore& from, std::span<const std::size_t> rows);

/// One state from the partial states of several ranks: particles sorted by gid (a gid held
/// twice is an error), bonds sorted by (gid_a, gid_b) and pair springs by (a, b), each kept
/// once where two ranks held a copy (the copies are equal: every rank that holds an
/// interaction evaluates it alike), wall and body springs sorted by (wall or body, particle)
/// keeping each particle's own order, body dynamics from the first part that has them, and the
/// tallies summed. step, time and bonds_formed come from the first part.
SimulationState merge(std::vector<SimulationState> parts);

} // namespace stalkdem::codec
