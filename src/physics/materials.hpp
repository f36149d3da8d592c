#pragma once
/// \file
/// Mixing rules that turn per-particle values into the effective pair values used by the
/// Hertz-Mindlin kernels. Pure functions: no storage, no MPI, no I/O.

#include <cmath>
#include <numbers>

namespace stalkdem::physics
{

/// Normal compliance (1 - nu^2) / E of one body (Hertz 1882; Johnson, Contact Mechanics
/// 1985, eq. 4.22): 1/E* = c_i + c_j.
inline double normalCompliance(double youngs, double poisson)
{
    return (1.0 - poisson * poisson) / youngs;
}

/// Shear compliance 2 (2 - nu) (1 + nu) / E = (2 - nu) / G of one body (Mindlin 1949 as used
/// by EDEM's Hertz-Mindlin (no slip)): 1/G* = g_i + g_j.
inline double shearCompliance(double youngs, double poisson)
{
    return 2.0 * (2.0 - poisson) * (1.0 + poisson) / youngs;
}

/// beta = ln e / sqrt(ln^2 e + pi^2), the damping ratio that EDEM's Hertz-Mindlin derives
/// from the coefficient of restitution e (Tsuji et al. 1992 form). beta <= 0; e = 1 gives 0.
inline double dampingBeta(double restitution)
{
    if (restitution >= 1.0)
        return 0.0;
    const double l = std::log(restitution);
    return l / std::sqrt(l * l + std::numbers::pi * std::numbers::pi);
}

/// 1 / (1/a + 1/b) with b = infinity allowed (walls: infinite radius and mass).
inline double harmonicPair(double a, double b)
{
    if (std::isinf(b))
        return a;
    if (std::isinf(a))
        return b;
    return a * b / (a + b);
}

/// Effective properties of one contact pair. Built by the caller from per-particle values and
/// the interaction table, so kernels never look up a material.
struct PairProperties
{
    double eff_radius = 0;       ///< R*, m
    double eff_mass = 0;         ///< m*, kg
    double eff_youngs = 0;       ///< E*, Pa
    double eff_shear = 0;        ///< G*, Pa
    double beta = 0;             ///< from restitution, see dampingBeta()
    double friction = 0;         ///< static friction coefficient mu_s
    double rolling_friction = 0; ///< rolling friction coefficient mu_r
};

} // namespace stalkdem::physics
