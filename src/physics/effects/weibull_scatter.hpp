#pragma once
/// \file
/// Random scatter of bond strength: every bond's critical stresses are multiplied by a
/// mean-one Weibull variate whose coefficient of variation is `magnitude`. The variate of a
/// bond is a hash of its two particle ids and the seed, so it is the same on any number of
/// ranks and across a restart.
///
/// Physical basis: natural fibres follow Weibull strength statistics with moduli of about 2-8
/// (bamboo: Wang & Shao 2014, Polymers 6, 3005) [moduli: inf], i.e. a coefficient of variation
/// of 0.15-0.5. The baseline gives every bond of a material pair the same strength.
/// Moves: peaks down (weakest links fail first), displacement at peak, more load drops after
/// the peak (roughness), and replicate-to-replicate variance.

#include "physics/effects/effect_types.hpp"

#include <cstdint>

namespace stalkdem::physics
{

struct WeibullScatter
{
    static constexpr std::string_view name = "weibull";
    static constexpr std::string_view summary =
        "bond strengths x a mean-one Weibull variate with coefficient of variation 'magnitude' "
        "(natural fibres: Weibull moduli 2-8, CoV 0.15-0.5)";
    static constexpr bool needs_stalk = false; ///< acts on bonds anywhere
    static constexpr bool needs_stalk_position = false;

    double magnitude = 0; ///< coefficient of variation of the strength factor
    double seed = 1;      ///< any integer; selects one realisation

    template <class F> void parameters(F&& f) { f("seed", seed, ParamKind::kNumber); }

    std::string_view problem() const
    {
        if (!(magnitude >= 0 && magnitude <= 2))
            return "magnitude (the coefficient of variation) must lie in [0, 2]";
        if (!(seed >= 0 && seed == std::floor(seed)))
            return "seed must be a non-negative integer";
        return {};
    }

    /// Weibull shape k whose coefficient of variation is `cov`:
    /// CoV^2 = Gamma(1 + 2/k) / Gamma(1 + 1/k)^2 - 1 (decreasing in k), by bisection in log k.
    static double shapeForCov(double cov)
    {
        auto cov_of = [](double k)
        {
            const double g1 = std::tgamma(1 + 1 / k), g2 = std::tgamma(1 + 2 / k);
            return std::sqrt(g2 / (g1 * g1) - 1);
        };
        double lo = std::log(0.3), hi = std::log(1e4);
        for (int it = 0; it < 200; ++it)
        {
            const double mid = 0.5 * (lo + hi);
            (cov_of(std::exp(mid)) > cov ? lo : hi) = mid;
        }
        return std::exp(0.5 * (lo + hi));
    }

    /// A uniform variate in (0, 1) from the bond's ids (SplitMix64 finaliser, Steele et al.
    /// 2014), independent of where and when the bond is formed.
    static double uniform(GlobalId a, GlobalId b, std::uint64_t seed)
    {
        std::uint64_t z = a * 0x9E3779B97F4A7C15ull ^ (b + 0x632BE59BD9B4E019ull) ^
                          (seed * 0xD1B54A32D192ED03ull);
        z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
        z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
        z ^= z >> 31;
        return (static_cast<double>(z >> 11) + 0.5) * 0x1.0p-53;
    }

    /// Called once the parameters are read.
    void prepare() { shape = magnitude > 0 ? shapeForCov(magnitude) : 0; }

    void apply(const BondSite& b, BondFactors& out) const
    {
        if (shape == 0)
            return;
        const double u = uniform(b.gid_a, b.gid_b, static_cast<std::uint64_t>(seed));
        out.strength *= std::pow(-std::log1p(-u), 1 / shape) / std::tgamma(1 + 1 / shape);
    }

    double shape = 0; ///< Weibull k for `magnitude`, set by prepare()
};

} // namespace stalkdem::physics
