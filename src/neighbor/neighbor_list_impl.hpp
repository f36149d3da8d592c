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

/// Cubic cells over the particles, as a CSR of particle indices per cell. The cell edge is at
/// least the interaction reach, so each particle only meets particles in its own and the 26
/// adjacent cells. Where a dense grid over the bounding box stays small (at most 8 cells per
/// particle) every cell is stored; otherwise only the occupied ones, sorted by a 64-bit key of
/// their coordinates. The sparse form keeps the edge at the reach however far apart the
/// particles are: a capped dense grid over a crusher run (stalks 1.7 m long, fragments thrown
/// metres away) had cells 17 times the reach across and tested hundreds of candidates per
/// particle. The dense form is kept where it fits because it is faster (no search).
class CellGrid
{
  public:
    CellGrid(const std::vector<Vec3>& x, std::size_t count, double min_edge)
    {
        Vec3 lo = Vec3::Constant(std::numeric_limits<double>::max());
        Vec3 hi = -lo;
        for (std::size_t i = 0; i < count; ++i)
        {
            lo = lo.cwiseMin(x[i]);
            hi = hi.cwiseMax(x[i]);
        }
        if (count == 0)
            lo = hi = Vec3::Zero();
        _lo = lo;
        _edge = std::max(min_edge, 1e-12);
        const double span = (hi - lo).maxCoeff();
        // Coordinates must fit kBits bits with one to spare for the +1 neighbour.
        while (std::isfinite(span) && span / _edge >= static_cast<double>(kMaxCoord))
            _edge *= 2.0;
        double cells = 1.0;
        for (int d = 0; d < 3; ++d)
        {
            _dims[d] = 1 + static_cast<long>(std::floor((hi[d] - lo[d]) / _edge));
            cells *= static_cast<double>(_dims[d]);
        }
        _dense = cells <= static_cast<double>(8 * count + 64);
        if (_dense)
            buildDense(x, count);
        else
            buildSparse(x, count);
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
        const std::size_t ncell = _start.size() - 1;
        for (std::size_t c = 0; c < ncell; ++c)
        {
            if (_start[c] == _start[c + 1])
                continue;
            for (std::uint32_t s = _start[c]; s < _start[c + 1]; ++s)
                for (std::uint32_t t = s + 1; t < _start[c + 1]; ++t)
                    f(_items[s], _items[t]);
            const std::array<long, 3> at = coordinates(c);
            for (const auto& o : kHalfStencil)
            {
                const std::size_t d = cellAt(at[0] + o[0], at[1] + o[1], at[2] + o[2]);
                if (d == kNone)
                    continue;
                for (std::uint32_t s = _start[c]; s < _start[c + 1]; ++s)
                    for (std::uint32_t t = _start[d]; t < _start[d + 1]; ++t)
                        f(_items[s], _items[t]);
            }
        }
    }

    bool dense() const { return _dense; }
    double edge() const { return _edge; }

  private:
    static constexpr int kBits = 21;
    static constexpr std::uint64_t kMask = (std::uint64_t{1} << kBits) - 1;
    static constexpr long kMaxCoord = (1L << kBits) - 2;
    static constexpr std::size_t kNone = static_cast<std::size_t>(-1);

    void buildDense(const std::vector<Vec3>& x, std::size_t count)
    {
        const auto ncell = static_cast<std::size_t>(_dims[0] * _dims[1] * _dims[2]);
        _start.assign(ncell + 1, 0);
        std::vector<std::uint32_t> cell_of(count);
        for (std::size_t i = 0; i < count; ++i)
        {
            const auto c = coordinatesOf(x[i]);
            cell_of[i] = static_cast<std::uint32_t>(linear(c[0], c[1], c[2]));
            ++_start[cell_of[i] + 1];
        }
        for (std::size_t c = 0; c < ncell; ++c)
            _start[c + 1] += _start[c];
        _items.resize(count);
        std::vector<std::uint32_t> fill(_start.begin(), _start.end() - 1);
        for (std::size_t i = 0; i < count; ++i)
            _items[fill[cell_of[i]]++] = static_cast<std::uint32_t>(i);
    }

    void buildSparse(const std::vector<Vec3>& x, std::size_t count)
    {
        std::vector<std::pair<std::uint64_t, std::uint32_t>> keyed(count);
        for (std::size_t i = 0; i < count; ++i)
        {
            const auto c = coordinatesOf(x[i]);
            keyed[i] = {pack(c[0], c[1], c[2]), static_cast<std::uint32_t>(i)};
        }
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

    std::array<long, 3> coordinatesOf(const Vec3& x) const
    {
        std::array<long, 3> c{};
        for (int d = 0; d < 3; ++d)
        {
            const double u = std::floor((x[d] - _lo[d]) / _edge);
            // A non-finite position lands in cell 0 instead of an undefined conversion.
            c[d] = u >= 0.0 ? std::min(static_cast<long>(std::min(u, 1e18)), _dims[d] - 1) : 0L;
        }
        return c;
    }
    std::array<long, 3> coordinates(std::size_t c) const
    {
        if (_dense)
        {
            const auto i = static_cast<long>(c);
            return {i % _dims[0], (i / _dims[0]) % _dims[1], i / (_dims[0] * _dims[1])};
        }
        const std::uint64_t key = _keys[c];
        return {static_cast<long>(key & kMask), static_cast<long>((key >> kBits) & kMask),
                static_cast<long>(key >> (2 * kBits))};
    }
    /// The cell at these coordinates, or kNone when outside the grid or (sparse) empty.
    std::size_t cellAt(long x, long y, long z) const
    {
        if (x < 0 || y < 0 || z < 0 || x >= _dims[0] || y >= _dims[1] || z >= _dims[2])
            return kNone;
        if (_dense)
            return linear(x, y, z);
        const std::uint64_t key = pack(x, y, z);
        const auto it = std::lower_bound(_keys.begin(), _keys.end(), key);
        return it != _keys.end() && *it == key ? static_cast<std::size_t>(it - _keys.begin())
                                               : kNone;
    }
    std::size_t linear(long x, long y, long z) const
    {
        return static_cast<std::size_t>((z * _dims[1] + y) * _dims[0] + x);
    }
    static std::uint64_t pack(long x, long y, long z)
    {
        return static_cast<std::uint64_t>(x) | (static_cast<std::uint64_t>(y) << kBits) |
               (static_cast<std::uint64_t>(z) << (2 * kBits));
    }

    Vec3 _lo;
    double _edge = 1.0;
    long _dims[3] = {1, 1, 1};
    bool _dense = true;
    std::vector<std::uint64_t> _keys; ///< sparse: key of each stored cell, ascending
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
