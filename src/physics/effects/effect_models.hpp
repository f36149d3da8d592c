#pragma once
/// \file
/// Registry of the bond effects of the effects library: one header per effect and one
/// alternative in BondEffect. Each alternative has a static `name` and `summary`, flags
/// `needs_stalk` and `needs_stalk_position` (checked by the deck), a
/// `magnitude` whose 0 is the baseline, `parameters(f)` naming its deck keys, and
/// `apply(site, factors)`; it may add `problem()` (an error text, empty when usable).
/// The crusher's effects (air drag, feed speed) act elsewhere: AirDrag in the force loop,
/// the feed speed on the [feed] velocity.

#include "physics/effects/moisture.hpp"
#include "physics/effects/node_zones.hpp"
#include "physics/effects/rate_dependence.hpp"
#include "physics/effects/skin_anisotropy.hpp"
#include "physics/effects/strength_gradient.hpp"
#include "physics/effects/weibull_scatter.hpp"

#include <variant>
#include <vector>

namespace stalkdem::physics
{

using BondEffect = std::variant<StrengthGradient, NodeZones, RateDependence, SkinAnisotropy,
                                WeibullScatter, Moisture>;

/// The product of every effect's factors for one bond.
inline BondFactors bondFactors(const std::vector<BondEffect>& effects, const BondSite& site)
{
    BondFactors f;
    for (const BondEffect& e : effects)
        std::visit([&](const auto& m) { m.apply(site, f); }, e);
    return f;
}

} // namespace stalkdem::physics
