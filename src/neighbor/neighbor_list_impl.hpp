#pragma once
/// \file
/// Template parts of neighbor_list.hpp: the cell grid and the incidence builder.

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <limits>
#include <utility>
#include <vector>

namespace stalkdem
{

/// Cubic cells over the particles, of which only the occupied ones are stored (sorted by a
/// 64-bit key of their three cell coordinates, as a CSR of particle indices). The cell edge is
/// at least the interaction reach, so each particle only meets particles in its own and the 26
/// adjacent cells. Storing occupied cells only keeps the edge at the reach however far apart
/// the particles are: a dense grid over the bounding box of a crusher run (stalks 1.7 m long,
/// fragments thrown metres away) had to widen its cells to 17 times the reach to stay small,
/// and then tested hundreds of candidates per particle.
class CellGrid
{
  public:
    CellGrid(const std::vector<Vec3>& x, std::size_t count, double min_edge)
    {
        Vec3 lo = Vec3::Constant(std::numeric_limits<double>::max());
        for (std::size_t i = 0; i < count; ++i)
            lo = lo.cwiseMin(x[i]);
        _lo = count == 0 ? Vec3::Zero() : lo;
        _edge = std::max(min_edge, 1e-12);
        Vec3 hi = _lo;
        for (std::size_t i = 0; i < count; ++i)
            hi = hi.cwiseMax(x[i]);
        // Coordinates must fit kBits bits with one to spare for the +1 neighbour.
        const double span = (hi - _lo).maxCoeff();
        while (std::isfinite(span) && span / _edge >= static_cast<double>(kMaxCoord))
            _edge *= 2.0;
        std::vector<std::pair<std::uint64_t, std::uint32_t>> keyed(count);
        for (std::size_t i = 0; i < count; ++i)
            keyed[i] = {cellKey(x[i]), static_cast<std::uint32_t>(i)};
        std::sort(keyed.begin(), keyed.end());
        _items.resize(count);
        for (std::size_t i = 0; i < count; ++i)
        {
            if (i == 0 || keyed[i].first != keyed[i - 1].first)
            {
                _keys.push_back(keyed[i].first);
                _start.push_back(static_cast<std::uint32_t>(i));
            }
            _items[i] = keyed[i].second;
        }
        _start.push_back(static_cast<std::uint32_t>(count));
    }

    /// Calls f(i, j) once for each unordered pair of particles in the same or adjacent cells.
    template <class F> void forEachCandidate(F&& f) const
    {
        static constexpr std::array<std::array<int, 3>, 13> kHalfStencil = {{{1, 0, 0},
                                                                             {-1, 1, 0},
                                                                             {0, 1, 0},
                                                                             {1, 1, 0},
                                                                             {-1, -1, 1},
                                                                             {0, -1, 1},
                                                                             {1, -1, 1},
                                                                             {-1, 0, 1},
                                                                             {0, 0, 1},
                                                                             {1, 0, 1},
                                                                             {-1, 1, 1},
                                                                             {0, 1, 1},
                                                                             {1, 1, 1}}};
        for (std::size_t c = 0; c < _keys.size(); ++c)
        {
            for (std::uint32_t s = _start[c]; s < _start[c + 1]; ++s)
                for (std::uint32_t t = s + 1; t < _start[c + 1]; ++t)
                    f(_items[s], _items[t]);
            const std::uint64_t key = _keys[c];
            const long coord[3] = {static_cast<long>(key & kMask),
                                   static_cast<long>((key >> kBits) & kMask),
                                   static_cast<long>(key >> (2 * kBits))};
            for (const auto& o : kHalfStencil)
            {
                const long nx = coord[0] + o[0], ny = coord[1] + o[1], nz = coord[2] + o[2];
                if (nx < 0 || ny < 0 || nz < 0)
                    continue;
                const std::size_t d = find(pack(nx, ny, nz));
                if (d == _keys.size())
                    continue;
                for (std::uint32_t s = _start[c]; s < _start[c + 1]; ++s)
                    for (std::uint32_t t = _start[d]; t < _start[d + 1]; ++t)
                        f(_items[s], _items[t]);
            }
        }
    }

    /// Occupied cells (for tests and diagnostics).
    std::size_t cells() const { return _keys.size(); }
    double edge() const { return _edge; }

  private:
    static constexpr int kBits = 21;
    static constexpr std::uint64_t kMask = (std::uint64_t{1} << kBits) - 1;
    static constexpr long kMaxCoord = (1L << kBits) - 2;

    static std::uint64_t pack(long x, long y, long z)
    {
        return static_cast<std::uint64_t>(x) | (static_cast<std::uint64_t>(y) << kBits) |
               (static_cast<std::uint64_t>(z) << (2 * kBits));
    }
    std::uint64_t cellKey(const Vec3& x) const
    {
        long c[3];
        for (int d = 0; d < 3; ++d)
        {
            const double u = std::floor((x[d] - _lo[d]) / _edge);
            // A non-finite position lands in cell 0 instead of an undefined conversion.
            c[d] = u >= 0.0 ? static_cast<long>(std::min(u, static_cast<double>(kMaxCoord))) : 0L;
        }
        return pack(c[0], c[1], c[2]);
    }
    /// Index of the occupied cell with this key, or cells() when it is empty.
    std::size_t find(std::uint64_t key) const
    {
        const auto it = std::lower_bound(_keys.begin(), _keys.end(), key);
        return it != _keys.end() && *it == key ? static_cast<std::size_t>(it - _keys.begin())
                                               : _keys.size();
    }

    Vec3 _lo;
    double _edge = 1.0;
    std::vector<std::uint64_t> _keys;
    std::vector<std::uint32_t> _start, _items;
};

inline IndexPair orderedPair(std::uint32_t i, std::uint32_t j, const std::vector<GlobalId>& gid)
{
    return gid[i] < gid[j] ? IndexPair{i, j} : IndexPair{j, i};
}

template <class PairRange>
void Incidence::build(const PairRange& pairs, std::size_t count, const std::vector<GlobalId>& gid)
{
    offset.assign(count + 1, 0);
    for (const auto& pr : pairs)
    {
        ++offset[pr.a + 1];
        ++offset[pr.b + 1];
    }
    for (std::size_t i = 0; i < count; ++i)
        offset[i + 1] += offset[i];
    entry.resize(offset[count]);
    std::vector<std::uint32_t> fill(offset.begin(), offset.end() - 1);
    std::uint32_t k = 0;
    for (const auto& pr : pairs)
    {
        entry[fill[pr.a]++] = (k << 1);
        entry[fill[pr.b]++] = (k << 1) | 1u;
        ++k;
    }
    // Sort each particle's row by partner gid: the summation order is then a property of the
    // particles alone, identical on every rank and after every migration.
    auto partner = [&](std::uint32_t e)
    {
        const auto& pr = pairs[e >> 1];
        return gid[(e & 1u) ? pr.a : pr.b];
    };
    for (std::size_t i = 0; i < count; ++i)
        std::sort(entry.begin() + offset[i], entry.begin() + offset[i + 1],
                  [&](std::uint32_t x, std::uint32_t y) { return partner(x) < partner(y); });
}

template <class Reach>
std::vector<IndexPair> pairsWithin(const ParticleStore& p, const Reach& reach, double max_reach)
{
    std::vector<IndexPair> out;
    const CellGrid grid(p.position, p.size(), 2.0 * max_reach);
    grid.forEachCandidate(
        [&](std::uint32_t i, std::uint32_t j)
        {
            const double cut = reach(i) + reach(j);
            if ((p.position[i] - p.position[j]).squaredNorm() < cut * cut)
                out.push_back(orderedPair(i, j, p.gid));
        });
    std::sort(out.begin(), out.end(),
              [&](const IndexPair& x, const IndexPair& y) {
                  return p.gid[x.a] != p.gid[y.a] ? p.gid[x.a] < p.gid[y.a]
                                                  : p.gid[x.b] < p.gid[y.b];
              });
    return out;
}

} // namespace stalkdem
