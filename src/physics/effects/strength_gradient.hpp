#pragma once
/// \file
/// Continuous strength and stiffness gradient along the stalk, inside each of the model's two
/// skin zones (lower: internodes below first_upper_internode; upper: the rest).
///
/// Physical basis: rind tensile strength falls from 178 to 81 MPa and its modulus from 35 to
/// 11 GPa between the bottom and top of the stalk over 9 internodes (Zhang L. et al. 2016,
/// BioResources 11(3) 6151), about 9 %/internode in strength and 13 %/internode in modulus.
/// The baseline has a step (lower and upper skin); the gradient adds the slope within a zone.
/// Moves: internodes 2 against 4 and 6 against 8 in the same direction in every test (a
/// saw-tooth across the zones that no per-zone recalibration removes).

#include "physics/effects/effect_types.hpp"

namespace stalkdem::physics
{

struct StrengthGradient
{
    static constexpr std::string_view name = "gradient";
    static constexpr std::string_view summary =
        "strength and stiffness fall by 'magnitude' (fraction) per internode towards the tip "
        "inside each skin zone, 1 at each zone's middle internode (Zhang et al. 2016: 0.09)";
    static constexpr bool needs_stalk = true;          ///< acts on the bonds of a [[stalk]] only
    static constexpr bool needs_stalk_position = true; ///< where on it, as built

    double magnitude = 0;          ///< g: relative strength change per internode
    double stiffness_ratio = 1.44; ///< stiffness slope / strength slope (Zhang 2016: 13 % / 9 %)

    template <class F> void parameters(F&& f)
    {
        f("stiffness_ratio", stiffness_ratio, ParamKind::kNumber);
    }

    void apply(const BondSite& b, BondFactors& out) const
    {
        if (!b.stalk)
            return;
        const StalkFrame& st = *b.stalk;
        const double c = st.internodeCoordinate(st.s(b.midpoint()));
        const double n = static_cast<double>(st.internode_lengths.size());
        const double split = st.first_upper_internode - 0.5;
        // Each zone's middle internode keeps its calibrated value.
        const double ref =
            c < split ? 0.5 * st.first_upper_internode : 0.5 * (st.first_upper_internode + n);
        out.strength *= std::exp(-magnitude * (c - ref));
        out.stiffness *= std::exp(-magnitude * stiffness_ratio * (c - ref));
    }
};

} // namespace stalkdem::physics
