#include "neighbor/neighbor_list.hpp"

#include <algorithm>

namespace stalkdem
{

void NeighborList::build(const ParticleStore& p, double skin)
{
    _skin = skin;
    double rmax = 0.0;
    for (double r : p.radius)
        rmax = std::max(rmax, r);
    const std::size_t n = p.size();
    const CellGrid grid(p.position, n, 2.0 * rmax + skin);
    _pairs.clear();
    const std::size_t n_owned = p.n_owned;
    grid.forEachCandidate(
        [&](std::uint32_t i, std::uint32_t j)
        {
            // A pair of two ghosts is another rank's business: it acts on no owned particle.
            if (i >= n_owned && j >= n_owned)
                return;
            if (!interacts(p.motion[i], p.motion[j]))
                return;
            const double cut = p.radius[i] + p.radius[j] + skin;
            if ((p.position[i] - p.position[j]).squaredNorm() < cut * cut)
                _pairs.push_back(orderedPair(i, j, p.gid));
        });
    // Particle-major order keeps the pair loop's memory access local; within a row, by the
    // partner's gid, the order its forces are summed in (owned and ghost partners mixed).
    const std::vector<GlobalId>& gid = p.gid;
    std::sort(_pairs.begin(), _pairs.end(),
              [&](const IndexPair& x, const IndexPair& y)
              { return x.a != y.a ? x.a < y.a : gid[x.b] < gid[y.b]; });
    _incidence.build(_pairs, n, p.gid);
    _ref_position.assign(p.position.begin(), p.position.end());
    ++_builds;
}

bool NeighborList::needsRebuild(const ParticleStore& p) const
{
    if (_ref_position.size() != p.size())
        return true;
    const double limit2 = 0.25 * _skin * _skin;
    for (std::size_t i = 0; i < p.size(); ++i)
        if ((p.position[i] - _ref_position[i]).squaredNorm() > limit2)
            return true;
    return false;
}

std::vector<IndexPair> bruteForcePairs(const ParticleStore& p, double skin)
{
    std::vector<IndexPair> out;
    for (std::uint32_t i = 0; i < p.size(); ++i)
        for (std::uint32_t j = i + 1; j < p.size(); ++j)
        {
            const double cut = p.radius[i] + p.radius[j] + skin;
            if ((p.position[i] - p.position[j]).squaredNorm() < cut * cut)
                out.push_back(orderedPair(i, j, p.gid));
        }
    return out;
}

} // namespace stalkdem
