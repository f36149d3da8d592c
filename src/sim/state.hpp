#pragma once
/// \file
/// The whole evolving state of a run, keyed by global ids so that it does not depend on how
/// the particles are listed or distributed: what a checkpoint holds. Together with the deck
/// (geometry, materials, motions) it continues a run bit for bit.

#include "mesh_io/rigid_body.hpp"
#include "particles/bond_store.hpp"
#include "particles/particle_store.hpp"

#include <cstdint>
#include <vector>

namespace stalkdem
{

/// Tangential spring of a particle-particle contact (gid a < gid b).
struct PairHistoryEntry
{
    GlobalId a, b;
    Vec3 disp;
};

/// Contact of a particle with an analytic plane wall (touching at the last evaluation).
struct WallHistoryEntry
{
    std::uint32_t wall;
    GlobalId id;
    Vec3 disp;
};

/// One particle-body contact's spring and normal, in the particle's order of contacts.
struct BodyHistoryEntry
{
    std::uint32_t body;
    GlobalId id;
    Vec3 normal, disp;
};

struct SimulationState
{
    std::int64_t step = 0;
    double time = 0;
    bool bonds_formed = false;
    std::uint64_t bonds_broken = 0;
    double contact_elastic = 0, bond_elastic = 0, dissipated = 0, external_work = 0;
    /// s, per crossing monitor and then the outflow: the first time a particle was past the
    /// plane (infinity: not yet). Merged over ranks by the minimum.
    std::vector<double> first_past;
    ParticleStore particles; ///< owned particles, every field (properties may vary at run time)
    BondStore bonds;         ///< every bond (local indices are not meaningful)
    std::vector<PairHistoryEntry> pair_history;
    std::vector<WallHistoryEntry> wall_history;
    std::vector<BodyHistoryEntry> body_history;
    std::vector<mesh::BodySystem::Dynamics> bodies;
};

} // namespace stalkdem
