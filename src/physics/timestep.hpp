#pragma once
/// \file
/// Critical time-step estimates. Pure functions of per-particle and per-bond values.

#include <cmath>
#include <numbers>

namespace stalkdem::physics
{

/// Rayleigh-wave time step of one sphere (Ning & Thornton; as used by EDEM and Li et al. 2005):
/// dt_R = pi R sqrt(rho / G) / (0.1631 nu + 0.8766), G = E / (2 (1 + nu)).
inline double rayleighTimeStep(double radius, double density, double youngs, double poisson)
{
    const double shear = youngs / (2.0 * (1.0 + poisson));
    return std::numbers::pi * radius * std::sqrt(density / shear) / (0.1631 * poisson + 0.8766);
}

/// Stability limit of velocity Verlet for a particle held by springs: dt < 2 / omega_max, and
/// by Gershgorin's theorem omega_max^2 <= 2 sum_k k_k / m for equal masses on both ends.
/// \param stiffness_sum sum of the spring stiffnesses (N/m, or N m/rad for rotation)
/// \param mass kg (or kg m^2 for rotation)
inline double springTimeStep(double stiffness_sum, double mass)
{
    if (stiffness_sum <= 0.0)
        return INFINITY;
    return 2.0 / std::sqrt(2.0 * stiffness_sum / mass);
}

} // namespace stalkdem::physics
