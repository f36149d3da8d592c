#pragma once
/// \file
/// What the effects library ([[effects]] in a deck) needs to place a bond on its stalk, and
/// the factors an effect applies. An effect is an unmodelled physical effect made switchable:
/// it changes the parameters a bond is formed with (or, for the crusher, adds a body force),
/// never a force kernel, and its magnitude 0 gives back the baseline model bit for bit.

#include "core/types.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <string_view>
#include <vector>

namespace stalkdem::physics
{

/// A stalk as the builder laid it out: the contiguous ids of its particles and the map from
/// a position to its distance s from the root end, s = cut_from + (x - origin) . axis.
struct StalkFrame
{
    GlobalId first_gid = 0, last_gid = 0; ///< inclusive
    Vec3 origin = Vec3::Zero();
    Vec3 axis = Vec3::UnitZ(); ///< unit, root to tip
    double cut_from = 0;       ///< m from the root end at the origin
    std::vector<double> internode_lengths;
    int first_upper_internode = 6;
    std::vector<int> skin_materials; ///< lower and upper skin material indices

    bool contains(GlobalId g) const { return g >= first_gid && g <= last_gid; }
    bool isSkin(int m) const
    {
        return std::find(skin_materials.begin(), skin_materials.end(), m) != skin_materials.end();
    }
    double s(const Vec3& x) const { return cut_from + (x - origin).dot(axis); }

    /// Continuous internode coordinate: k at internode k's mid-length (1-based), k +/- 0.5 at
    /// its nodes, so that a gradient "per internode" is linear in it.
    double internodeCoordinate(double s_m) const
    {
        double start = 0;
        const std::size_t n = internode_lengths.size();
        for (std::size_t k = 0; k < n; ++k)
        {
            const double len = internode_lengths[k];
            if (s_m < start + len || k + 1 == n)
                return static_cast<double>(k + 1) + (s_m - start) / len - 0.5;
            start += len;
        }
        return 0.0;
    }

    /// Distance (m) from s to the nearest node (an internode boundary; the stalk ends are not
    /// nodes).
    double nodeDistance(double s_m) const
    {
        double best = std::numeric_limits<double>::infinity(), node = 0;
        for (std::size_t k = 0; k + 1 < internode_lengths.size(); ++k)
        {
            node += internode_lengths[k];
            best = std::min(best, std::abs(s_m - node));
        }
        return best;
    }
};

/// One bond about to be formed: its particles and, when both are on one stalk, that stalk.
struct BondSite
{
    GlobalId gid_a = 0, gid_b = 0;
    int material_a = 0, material_b = 0;
    Vec3 position_a = Vec3::Zero(), position_b = Vec3::Zero();
    const StalkFrame* stalk = nullptr;

    Vec3 midpoint() const { return 0.5 * (position_a + position_b); }
    Vec3 direction() const { return (position_b - position_a).normalized(); }
};

/// Multipliers on a bond's parameters: stiffness on S_n and S_t, strength on sigma_c and
/// tau_c. The softening bond's fracture energy is left alone (it is a separate parameter).
struct BondFactors
{
    double stiffness = 1.0;
    double strength = 1.0;
};

/// How a deck gives an effect's parameter.
enum class ParamKind
{
    kNumber,
    kLength, ///< metres, or a string with a unit ("20 mm")
};

} // namespace stalkdem::physics
