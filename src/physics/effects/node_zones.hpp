#pragma once
/// \file
/// Node (joint) zones with their own bond properties: bonds whose midpoint lies within
/// half_width of a node are scaled by 1 + magnitude (strength) and 1 + stiffness_ratio *
/// magnitude (stiffness).
///
/// Physical basis: stalks break by creasing within 4 cm of a node (Robertson et al., Crop
/// Science, forensic lodging study); specimens containing a node have a lower longitudinal
/// modulus than pure internode specimens (Al-Zube et al. 2018, Plant Methods 14:11), while the
/// node's diaphragm stiffens the section against transverse crushing. The sign is therefore
/// test-dependent and left to the data: magnitude < 0 weakens the node zone.
/// Moves: the specimens whose span or platen covers a node, by how much of the node zone
/// they load; nothing in specimens far from a node.

#include "physics/effects/effect_types.hpp"

namespace stalkdem::physics
{

struct NodeZones
{
    static constexpr std::string_view name = "nodes";
    static constexpr std::string_view summary =
        "bonds within 'half_width' (20 mm) of a node: strength x (1 + magnitude), stiffness "
        "x (1 + stiffness_ratio * magnitude) (Robertson et al.: failures within 4 cm of a node)";
    static constexpr bool needs_stalk = true;          ///< acts on the bonds of a [[stalk]] only
    static constexpr bool needs_stalk_position = true; ///< where on it, as built

    double magnitude = 0;
    double half_width = 0.02; ///< m; Robertson et al.: creases within 4 cm of the node [inf]
    double stiffness_ratio = 1.0;

    template <class F> void parameters(F&& f)
    {
        f("half_width", half_width, ParamKind::kLength);
        f("stiffness_ratio", stiffness_ratio, ParamKind::kNumber);
    }

    void apply(const BondSite& b, BondFactors& out) const
    {
        if (!b.stalk || b.stalk->nodeDistance(b.stalk->s(b.midpoint())) > half_width)
            return;
        out.strength *= 1.0 + magnitude;
        out.stiffness *= 1.0 + stiffness_ratio * magnitude;
    }
};

} // namespace stalkdem::physics
