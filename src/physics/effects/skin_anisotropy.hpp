#pragma once
/// \file
/// Transverse-against-axial anisotropy of the skin: skin-skin bonds more than `angle` away
/// from the stalk axis (hoop and radial bonds) are scaled by 1 + magnitude (strength) and
/// 1 + stiffness_ratio * magnitude (stiffness); the axial ones keep their values.
///
/// Physical basis: the rind is a fibre composite with its fibres along the stalk. Its
/// longitudinal modulus is 6-16 GPa (Al-Zube et al. 2018, Plant Methods 14:11) against about
/// 0.16 GPa in transverse compression (Agriculture 2024, 14, 2075), and Cook's group measures
/// the transverse moduli of rind and pith separately because transverse buckling governs
/// failure. An isotropic bond set is a compromise between bending (axial tension) and
/// compression (hoop bending of the ring). magnitude < 0: weaker across the fibres.
/// Moves: compression against bending in opposite directions; impact little.

#include "physics/effects/effect_types.hpp"

namespace stalkdem::physics
{

struct SkinAnisotropy
{
    static constexpr std::string_view name = "anisotropy";
    static constexpr std::string_view summary =
        "skin-skin bonds more than 'angle' (45 deg) off the stalk axis: strength x (1 + "
        "magnitude), stiffness x (1 + stiffness_ratio * magnitude) (rind fibres run axially)";
    static constexpr bool needs_stalk = true; ///< acts on the bonds of a [[stalk]] only
    static constexpr bool needs_stalk_position = false;

    double magnitude = 0;
    double angle_deg = 45; ///< degrees from the axis beyond which a bond counts as transverse
    double stiffness_ratio = 1.0;

    template <class F> void parameters(F&& f)
    {
        f("angle", angle_deg, ParamKind::kNumber);
        f("stiffness_ratio", stiffness_ratio, ParamKind::kNumber);
    }

    std::string_view problem() const
    {
        if (!(angle_deg > 0 && angle_deg < 90))
            return "angle must lie between 0 and 90 degrees";
        if (!(1.0 + magnitude > 0) || !(1.0 + stiffness_ratio * magnitude > 0))
            return "the factors 1 + magnitude and 1 + stiffness_ratio * magnitude must be > 0";
        return {};
    }

    void apply(const BondSite& b, BondFactors& out) const
    {
        if (!b.stalk || !b.stalk->isSkin(b.material_a) || !b.stalk->isSkin(b.material_b))
            return;
        const double pi = std::acos(-1.0);
        if (std::abs(b.direction().dot(b.stalk->axis)) >= std::cos(angle_deg * pi / 180.0))
            return;
        out.strength *= 1.0 + magnitude;
        out.stiffness *= 1.0 + stiffness_ratio * magnitude;
    }
};

} // namespace stalkdem::physics
