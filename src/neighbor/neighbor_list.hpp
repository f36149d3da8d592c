#pragma once
/// \file
/// Cell list plus Verlet list with a skin. A pair enters the list when the centre distance is
/// below r_i + r_j + skin; the list is rebuilt once any particle has moved more than skin/2
/// since the last build, which guarantees that no contact is missed in between.

#include "particles/particle_store.hpp"

#include <cstdint>
#include <vector>

namespace stalkdem
{

/// A candidate pair of local indices, ordered so that gid[a] < gid[b]. The ordering makes a
/// pair's evaluation independent of which rank or which loop finds it.
struct IndexPair
{
    std::uint32_t a, b;
};

/// For each particle, the interactions that touch it, sorted by the partner's global id, so
/// that forces are summed in an order that does not depend on the decomposition.
struct Incidence
{
    std::vector<std::uint32_t> offset; ///< CSR row pointer, size n + 1
    std::vector<std::uint32_t> entry;  ///< (interaction index << 1) | (1 if particle is b)

    /// Build from interactions given as (a, b) local pairs; `count` particles.
    template <class PairRange>
    void build(const PairRange& pairs, std::size_t count, const std::vector<GlobalId>& gid);
};

class NeighborList
{
  public:
    /// Rebuild cells and pairs for all particles (owned and ghost) with the given skin (m).
    /// Pairs of two ghosts are left out: they act on no owned particle. So are pairs of two
    /// held particles and pairs with a retired one (see MotionFlags): they interact with
    /// nothing.
    void build(const ParticleStore& p, double skin);

    /// True when some particle moved more than skin/2 since the last build (or none yet), or
    /// after invalidate().
    bool needsRebuild(const ParticleStore& p) const;

    /// The next needsRebuild() is true: particles were held or retired since the build.
    void invalidate() { _ref_position.clear(); }

    const std::vector<IndexPair>& pairs() const { return _pairs; }
    const Incidence& incidence() const { return _incidence; }
    std::size_t builds() const { return _builds; }

  private:
    std::vector<IndexPair> _pairs;
    Incidence _incidence;
    std::vector<Vec3> _ref_position;
    double _skin = 0.0;
    std::size_t _builds = 0;
};

/// Brute-force O(n^2) list of pairs closer than r_i + r_j + skin, for tests.
std::vector<IndexPair> bruteForcePairs(const ParticleStore& p, double skin);

/// All pairs with centre distance below `reach(i) + reach(j)`, found with a cell list (used
/// by bond formation, whose contact radii can be much larger than the physical radii).
template <class Reach>
std::vector<IndexPair> pairsWithin(const ParticleStore& p, const Reach& reach, double max_reach);

} // namespace stalkdem

#include "neighbor/neighbor_list_impl.hpp"
