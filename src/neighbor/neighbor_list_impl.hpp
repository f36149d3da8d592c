#pragma once
/// \file
/// Template parts of neighbor_list.hpp: the cell grid and the incidence builder.

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>

namespace stalkdem
{

/// Uniform grid of cubic cells over the particles' bounding box, stored as a CSR of particle
/// indices per cell. The cell edge is at least the interaction reach, so each particle only
/// meets particles in its own and the 26 adjacent cells.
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
        // Keep the grid no larger than a few cells per particle: a far-flying particle must
        // not make the grid explode.
        for (;;)
        {
            for (int d = 0; d < 3; ++d)
                _dims[d] = 1 + static_cast<long>(std::floor((hi[d] - lo[d]) / _edge));
            if (_dims[0] * _dims[1] * _dims[2] <= static_cast<long>(8 * count + 64))
                break;
            _edge *= 1.5;
        }
        const std::size_t ncell = static_cast<std::size_t>(_dims[0] * _dims[1] * _dims[2]);
        _start.assign(ncell + 1, 0);
        _cell_of.resize(count);
        for (std::size_t i = 0; i < count; ++i)
        {
            _cell_of[i] = cellIndex(x[i]);
            ++_start[_cell_of[i] + 1];
        }
        for (std::size_t c = 0; c < ncell; ++c)
            _start[c + 1] += _start[c];
        _items.resize(count);
        std::vector<std::uint32_t> fill(_start.begin(), _start.end() - 1);
        for (std::size_t i = 0; i < count; ++i)
            _items[fill[_cell_of[i]]++] = static_cast<std::uint32_t>(i);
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
        for (long cz = 0; cz < _dims[2]; ++cz)
            for (long cy = 0; cy < _dims[1]; ++cy)
                for (long cx = 0; cx < _dims[0]; ++cx)
                {
                    const std::size_t c = linear(cx, cy, cz);
                    for (std::uint32_t s = _start[c]; s < _start[c + 1]; ++s)
                        for (std::uint32_t t = s + 1; t < _start[c + 1]; ++t)
                            f(_items[s], _items[t]);
                    for (const auto& o : kHalfStencil)
                    {
                        const long nx = cx + o[0], ny = cy + o[1], nz = cz + o[2];
                        if (nx < 0 || ny < 0 || nz < 0 || nx >= _dims[0] || ny >= _dims[1] ||
                            nz >= _dims[2])
                            continue;
                        const std::size_t d = linear(nx, ny, nz);
                        for (std::uint32_t s = _start[c]; s < _start[c + 1]; ++s)
                            for (std::uint32_t t = _start[d]; t < _start[d + 1]; ++t)
                                f(_items[s], _items[t]);
                    }
                }
    }

  private:
    std::size_t linear(long x, long y, long z) const
    {
        return static_cast<std::size_t>((z * _dims[1] + y) * _dims[0] + x);
    }
    std::size_t cellIndex(const Vec3& x) const
    {
        long c[3];
        for (int d = 0; d < 3; ++d)
            c[d] = std::clamp(static_cast<long>(std::floor((x[d] - _lo[d]) / _edge)), 0L,
                              _dims[d] - 1);
        return linear(c[0], c[1], c[2]);
    }

    Vec3 _lo;
    double _edge = 1.0;
    long _dims[3] = {1, 1, 1};
    std::vector<std::uint32_t> _start, _items, _cell_of;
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
