#pragma once
/// \file
/// Loading-rate dependence of bond strength (and optionally stiffness): a factor
/// 1 + magnitude * log10(loading_rate / reference_rate), the same for every bond of a deck.
///
/// Physical basis: lignocellulosic materials strengthen and stiffen by a few per cent per
/// decade of loading rate [inf; guide section 2, effect 4]; the paper's press tests run at
/// 5 and 10 mm/min while its pendulum and the crusher's hammers strike at metres per second,
/// 4 to 6 decades faster. A rate-free model calibrated on both leaves residuals of opposite
/// sign in impact and in the press tests. loading_rate is the REAL test's speed (the deck
/// states it), not the simulation's accelerated press speed.
/// Moves: impact energy against bending and compression peaks, in opposite directions.

#include "physics/effects/effect_types.hpp"

namespace stalkdem::physics
{

struct RateDependence
{
    static constexpr std::string_view name = "rate";
    static constexpr std::string_view summary =
        "strength x (1 + magnitude * log10(loading_rate / reference_rate)); loading_rate "
        "(m/s) is the real test's speed; reference 10 mm/min (the paper's compression speed)";
    static constexpr bool needs_stalk = false; ///< acts on bonds anywhere
    static constexpr bool needs_stalk_position = false;

    double magnitude = 0;               ///< C: relative strength change per decade of rate
    double loading_rate = 0;            ///< m/s of the real test this deck stands for
    double reference_rate = 10e-3 / 60; ///< m/s; paper: compression at 10 mm/min
    double stiffness_ratio = 0;         ///< stiffness slope / strength slope

    template <class F> void parameters(F&& f)
    {
        f("loading_rate", loading_rate, ParamKind::kNumber);
        f("reference_rate", reference_rate, ParamKind::kNumber);
        f("stiffness_ratio", stiffness_ratio, ParamKind::kNumber);
    }

    double decades() const { return std::log10(loading_rate / reference_rate); }

    /// Empty when usable; otherwise what the deck must give.
    std::string_view problem() const
    {
        if (!(loading_rate > 0) || !(reference_rate > 0))
            return "loading_rate and reference_rate must be > 0 (m/s)";
        if (!(1.0 + magnitude * decades() > 0) ||
            !(1.0 + stiffness_ratio * magnitude * decades() > 0))
            return "magnitude * log10(loading_rate / reference_rate) must stay above -1";
        return {};
    }

    void apply(const BondSite&, BondFactors& out) const
    {
        out.strength *= 1.0 + magnitude * decades();
        out.stiffness *= 1.0 + stiffness_ratio * magnitude * decades();
    }
};

} // namespace stalkdem::physics
