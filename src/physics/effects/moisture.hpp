#pragma once
/// \file
/// Moisture content different from the one the parameters stand for: every bond's strength
/// x (1 - strength_coefficient * magnitude) and stiffness, and the stalk particles' contact
/// modulus, x (1 - stiffness_coefficient * magnitude); magnitude is the moisture difference
/// (reality - model) as a fraction (0.05 = 5 percentage points wetter).
///
/// Physical basis: rind modulus falls as water content rises (Sutherland et al. 2023, Plant
/// Methods, doi 10.1186/s13007-023-01039-5); in canola stems shear and bending strength and E
/// fall with moisture (Hoseinzadeh & Shirneshan 2012). Default coefficients are the wood
/// analogue below fibre saturation, about 2 % (E) and 4 % (strength) per 1 % moisture (USDA
/// Wood Handbook FPL-GTR-190, 2010, ch. 5) [inf for stalks]. Every bond moves together, so the
/// effect is nearly indistinguishable from recalibrated strengths at one moisture level; the
/// contact modulus is what sets it apart.
/// Moves: all peaks and energies together; initial stiffness.

#include "physics/effects/effect_types.hpp"

namespace stalkdem::physics
{

struct Moisture
{
    static constexpr std::string_view name = "moisture";
    static constexpr std::string_view summary =
        "moisture 'magnitude' (fraction) above the model's: strengths x (1 - 4 m), bond "
        "stiffness and stalk contact modulus x (1 - 2 m) (wood analogue, USDA Wood Handbook)";
    static constexpr bool needs_stalk = false; ///< acts on bonds anywhere
    static constexpr bool needs_stalk_position = false;

    double magnitude = 0;
    double strength_coefficient = 4.0;  ///< per unit moisture fraction (Wood Handbook analogue)
    double stiffness_coefficient = 2.0; ///< per unit moisture fraction (Wood Handbook analogue)

    template <class F> void parameters(F&& f)
    {
        f("strength_coefficient", strength_coefficient, ParamKind::kNumber);
        f("stiffness_coefficient", stiffness_coefficient, ParamKind::kNumber);
    }

    double strengthFactor() const { return 1.0 - strength_coefficient * magnitude; }
    double stiffnessFactor() const { return 1.0 - stiffness_coefficient * magnitude; }

    std::string_view problem() const
    {
        if (!(strengthFactor() > 0) || !(stiffnessFactor() > 0))
            return "1 - coefficient * magnitude must stay > 0 for strength and stiffness";
        return {};
    }

    void apply(const BondSite&, BondFactors& out) const
    {
        out.strength *= strengthFactor();
        out.stiffness *= stiffnessFactor();
    }

    /// The contact modulus of a stalk particle.
    double contactModulusFactor() const { return stiffnessFactor(); }
};

} // namespace stalkdem::physics
