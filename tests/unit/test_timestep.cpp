/// \file
/// Critical time-step estimates (physics/timestep.hpp) against values worked out here.
///  - Rayleigh step (Ning & Thornton; Li, Xu & Thornton 2005, as used by EDEM):
///    dt_R = pi R sqrt(rho / G) / (0.1631 nu + 0.8766), G = E / (2 (1 + nu)).
///  - Verlet stability of a mass on springs: dt = 2 / omega with omega^2 = 2 sum k / m
///    (Gershgorin bound of the stiffness matrix for equal masses at both spring ends).

#include "physics/timestep.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <numbers>

namespace
{

using stalkdem::physics::rayleighTimeStep;
using stalkdem::physics::springTimeStep;

/// Hand calculation for a glass sphere (Chung & Ooi 2011 test 1 material): R = 10 mm,
/// E = 48 GPa, nu = 0.2, rho = 2800 kg/m^3.
///   G = 48e9 / 2.4 = 2.0e10 Pa
///   sqrt(rho / G) = sqrt(1.4e-7) = 3.7416573867739413e-4 s/m
///   0.1631 * 0.2 + 0.8766 = 0.90922
///   dt_R = pi * 0.01 * 3.7416573867739413e-4 / 0.90922 = 1.1754785e-5 / 0.90922 = 1.2928404e-5 s
/// (the digits of dt_R written out by hand, so the test does not reuse the formula's code).
TEST(Timestep, RayleighGlassSphereByHand)
{
    const double expected = 1.2928404e-5;
    // 1e-6 relative: the hand value is given to 8 significant digits.
    EXPECT_NEAR(rayleighTimeStep(0.010, 2800.0, 4.8e10, 0.2), expected, 1e-6 * expected);
}

/// The demo's lower-skin sphere: R = 2 mm, E = 8.288 GPa, nu = 0.3, rho = 1000 kg/m^3.
///   G = 8.288e9 / 2.6 = 3.1876923e9 Pa; sqrt(rho/G) = 5.600951e-4; 0.1631*0.3 + 0.8766 = 0.92553
///   dt_R = pi * 2e-3 * 5.600951e-4 / 0.92553 = 3.80234e-6 s
TEST(Timestep, RayleighDemoSphereByHand)
{
    const double expected = 3.80234e-6;
    // 5e-6 relative: the hand value has 6 significant digits.
    EXPECT_NEAR(rayleighTimeStep(2e-3, 1000.0, 8.288e9, 0.3), expected, 5e-6 * expected);
}

/// Scaling laws that follow from the formula: linear in R, sqrt in rho, 1/sqrt in E.
TEST(Timestep, RayleighScalings)
{
    const double base = rayleighTimeStep(1e-3, 1000.0, 1e9, 0.25);
    EXPECT_NEAR(rayleighTimeStep(3e-3, 1000.0, 1e9, 0.25) / base, 3.0, 1e-12);
    EXPECT_NEAR(rayleighTimeStep(1e-3, 4000.0, 1e9, 0.25) / base, 2.0, 1e-12);
    EXPECT_NEAR(rayleighTimeStep(1e-3, 1000.0, 4e9, 0.25) / base, 0.5, 1e-12);
}

/// k = 2e4 N/m, m = 2e-3 kg: 2 k / m = 2e7 s^-2, sqrt = 4472.13595499958 s^-1,
/// dt = 2 / 4472.13595499958 = 4.47213595499958e-4 s.
TEST(Timestep, SpringStepByHand)
{
    const double expected = 4.47213595499958e-4;
    EXPECT_NEAR(springTimeStep(2e4, 2e-3), expected, 1e-12 * expected);
    // Rotation: k = 0.5 N m/rad, I = 2e-9 kg m^2: 2 k / I = 5e8, sqrt = 22360.6797749979,
    // dt = 8.944271909999159e-5 s.
    EXPECT_NEAR(springTimeStep(0.5, 2e-9), 8.944271909999159e-5, 1e-12 * 8.944271909999159e-5);
}

/// A four-times stiffer spring halves the step; no spring gives no limit.
TEST(Timestep, SpringStepScalingAndNoSpring)
{
    EXPECT_NEAR(springTimeStep(4e4, 1e-3) / springTimeStep(1e4, 1e-3), 0.5, 1e-12);
    EXPECT_TRUE(std::isinf(springTimeStep(0.0, 1e-3)));
}

} // namespace
