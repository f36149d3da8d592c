/// \file
/// Oblique impact of a sphere on a plane wall in gross sliding, after Chung & Ooi (2011) test 4
/// (Granular Matter 13, 643-656): aluminium oxide sphere (E = 380 GPa, nu = 0.23, rho = 4000,
/// R = 2.5 mm) on an aluminium alloy wall (E = 70 GPa, nu = 0.33, rho = 2700), |v| = 3.9 m/s at
/// angle theta from the wall normal, mu = 0.092, no initial spin, gravity off.
///
/// We use e = 1 (no damping) instead of the paper's 0.98 so that the normal impulse is exactly
/// known. When the contact slides for the whole impact (tan theta > 3.5 mu (1 + e), i.e.
/// theta > 32.8 deg for e = 1), rigid-body impact theory (e.g. Maw, Barber & Fawcett 1976; the
/// sliding branch in Chung & Ooi sec. 3.4) gives, with v_n, v_t the incoming normal and
/// tangential speeds of the centre:
///   tangential impulse = mu x normal impulse = mu m (1 + e) v_n
///   e_t = v_t' / v_t = 1 - mu (1 + e) / tan theta           (centre-of-mass velocity)
///   omega' = (5/2) mu (1 + e) v_n / R                        (I = 2/5 m R^2)
/// The spin axis is n x v_t-direction for the wall normal n pointing into the particle region
/// (here n = +z, v_t along +x: omega' along +y, the sense of forward rolling).
/// To isolate the tangential part from the small discretisation error of the normal rebound,
/// the theory is evaluated with the measured normal restitution e_m = -v_n'/v_n (which itself
/// must be 1 within 1e-3). Tolerance: 1 % relative on v_t' and on omega'.
///
/// The lever arm of the friction force is R - delta(t) in the simulation (the contact point lies
/// on the wall), R in the rigid-body theory. While sliding, the friction force is mu F_n, so the
/// spin is lower by the force-weighted mean overlap: for an elastic Hertz impact
///   <delta>_F / delta_max = int x^(5/2) (1 - x^(5/2))^(-1/2) dx / int x^(3/2) (...)^(-1/2) dx
///                         = B(7/5, 1/2) / B(1, 1/2) = 0.8176   (x = delta/delta_max over 0..1)
/// with delta_max = (15 m v_n^2 / (16 E* sqrt(R)))^(2/5) (Hertz; wall: R* = R, m* = m). The spin
/// is also checked against omega'_theory (1 - <delta>_F / R) within 1e-5.

#include "deck/deck.hpp"
#include "sim/simulation.hpp"

#include <fmt/format.h>
#include <gtest/gtest.h>

#include <cmath>
#include <iostream>
#include <numbers>
#include <string>

namespace
{

// Chung & Ooi (2011) test 4 materials and parameters.
constexpr double kSphereE = 3.8e11, kSphereNu = 0.23, kSphereRho = 4000.0;
constexpr double kWallE = 7.0e10, kWallNu = 0.33, kWallRho = 2700.0;
constexpr double kRadius = 2.5e-3; ///< m
constexpr double kSpeed = 3.9;     ///< m/s
constexpr double kFriction = 0.092;
constexpr double kTolerance = 0.01; ///< relative, on v_t' and omega'

/// Force-weighted mean overlap over the maximum overlap of an elastic Hertz impact (header):
/// B(7/5, 1/2) / B(1, 1/2) = Gamma(7/5) Gamma(1/2) / (2 Gamma(19/10)).
double meanOverlapRatio()
{
    return std::tgamma(1.4) * std::tgamma(0.5) / (2.0 * std::tgamma(1.9));
}

/// Rayleigh time step pi R sqrt(rho/G) / (0.1631 nu + 0.8766) (Ning & Thornton; Li et al. 2005).
double rayleighStep()
{
    const double shear = kSphereE / (2.0 * (1.0 + kSphereNu));
    return std::numbers::pi * kRadius * std::sqrt(kSphereRho / shear) /
           (0.1631 * kSphereNu + 0.8766);
}

std::string deckText(double vx, double vz, double dt)
{
    return fmt::format(R"(
[simulation]
dt = {dt:.17g}
duration = 1e-3
gravity = [0.0, 0.0, 0.0]

[[materials]]
name = "al_oxide"
youngs_modulus = {Es:.17g}
poisson_ratio = {nus:.17g}
density = {rhos:.17g}

[[materials]]
name = "al_alloy"
youngs_modulus = {Ew:.17g}
poisson_ratio = {nuw:.17g}
density = {rhow:.17g}

[[interactions]]
materials = ["al_oxide", "al_oxide"]
restitution = 1.0
friction = {mu:.17g}

[[interactions]]
materials = ["al_oxide", "al_alloy"]
restitution = 1.0
friction = {mu:.17g}

[[walls]]
type = "plane"
point = [0.0, 0.0, 0.0]
normal = [0.0, 0.0, 1.0]
material = "al_alloy"

[[particle]]
material = "al_oxide"
radius = {r:.17g}
position = [0.0, 0.0, {z:.17g}]
velocity = [{vx:.17g}, 0.0, {vz:.17g}]
)",
                       fmt::arg("dt", dt), fmt::arg("Es", kSphereE), fmt::arg("nus", kSphereNu),
                       fmt::arg("rhos", kSphereRho), fmt::arg("Ew", kWallE),
                       fmt::arg("nuw", kWallNu), fmt::arg("rhow", kWallRho),
                       fmt::arg("mu", kFriction), fmt::arg("r", kRadius),
                       fmt::arg("z", kRadius + 1e-6), fmt::arg("vx", vx), fmt::arg("vz", vz));
}

class ObliqueImpact : public ::testing::TestWithParam<double>
{
};

TEST_P(ObliqueImpact, GrossSlidingMatchesRigidBodyTheory)
{
    const double theta = GetParam() * std::numbers::pi / 180.0;
    const double vt = kSpeed * std::sin(theta), vn = kSpeed * std::cos(theta);
    // Precondition of the sliding branch (with e = 1).
    ASSERT_GT(std::tan(theta), 3.5 * kFriction * 2.0);

    const double dt = 0.01 * rayleighStep();
    const auto deck = stalkdem::deck::parseDeck(deckText(vt, -vn, dt), "oblique");
    stalkdem::Simulation sim(deck.setup);
    const auto& p = sim.particles();
    bool touched = false;
    std::int64_t s = 0;
    for (; s < 100000; ++s)
    {
        sim.step();
        const double overlap = kRadius - p.position[0].z(); // wall at z = 0, at rest
        touched = touched || overlap > 0.0;
        if (touched && overlap <= 0.0)
            break;
    }
    ASSERT_TRUE(touched && s < 100000) << "the impact did not finish";

    const double vt_out = p.velocity[0].x(), vn_out = p.velocity[0].z();
    const double omega_out = p.angular_velocity[0].y();
    const double e_m = vn_out / vn;
    const double et_theory = 1.0 - kFriction * (1.0 + e_m) / std::tan(theta);
    const double vt_theory = et_theory * vt;
    const double omega_theory = 2.5 * kFriction * (1.0 + e_m) * vn / kRadius;
    // Lever-arm correction (header): Hertz maximum overlap against the wall.
    const double e_star =
        1.0 / ((1.0 - kSphereNu * kSphereNu) / kSphereE + (1.0 - kWallNu * kWallNu) / kWallE);
    const double mass = kSphereRho * 4.0 / 3.0 * std::numbers::pi * std::pow(kRadius, 3);
    const double delta_max =
        std::pow(15.0 * mass * vn * vn / (16.0 * e_star * std::sqrt(kRadius)), 0.4);
    const double omega_arm = omega_theory * (1.0 - meanOverlapRatio() * delta_max / kRadius);
    // Still sliding at separation: contact-point speed v_t' - omega' R > 0.
    const double slip_out = vt_out - omega_out * kRadius;
    std::cout << fmt::format(
        "OBLIQUE theta = {:4.1f} deg: e_n = {:.6f}; e_t = {:.6f} (theory {:.6f}, error {:+.2e}); "
        "omega' = {:.3f} rad/s (theory {:.3f}, error {:+.2e}; with lever arm R - delta {:.3f}, "
        "error {:+.2e}); exit slip {:.4f} m/s; |omega_x|+|omega_z| = {:.1e}\n",
        GetParam(), e_m, vt_out / vt, et_theory, vt_out / vt_theory - 1.0, omega_out, omega_theory,
        omega_out / omega_theory - 1.0, omega_arm, omega_out / omega_arm - 1.0, slip_out,
        std::abs(p.angular_velocity[0].x()) + std::abs(p.angular_velocity[0].z()));
    // Normal rebound of the undamped Hertz contact: 1 within 1e-3.
    EXPECT_NEAR(e_m, 1.0, 1e-3);
    // Tolerance 1 % relative (the brief).
    EXPECT_NEAR(vt_out, vt_theory, kTolerance * vt_theory);
    EXPECT_NEAR(omega_out, omega_theory, kTolerance * omega_theory);
    // Tolerance 1e-5 relative once the lever arm R - delta is accounted for (measured ~2e-9).
    EXPECT_NEAR(omega_out, omega_arm, 1e-5 * omega_arm);
    // Also against the pure e = 1 theory, same tolerance.
    EXPECT_NEAR(vt_out, (1.0 - 2.0 * kFriction / std::tan(theta)) * vt, kTolerance * vt);
    EXPECT_GT(slip_out, 0.0);
    // Motion stays in the x-z plane: no lateral velocity or off-axis spin.
    EXPECT_NEAR(p.velocity[0].y(), 0.0, 1e-12);
    EXPECT_NEAR(p.angular_velocity[0].x(), 0.0, 1e-9 * omega_theory);
    EXPECT_NEAR(p.angular_velocity[0].z(), 0.0, 1e-9 * omega_theory);
}

INSTANTIATE_TEST_SUITE_P(ChungOoiTest4, ObliqueImpact, ::testing::Values(40.0, 50.0, 60.0, 80.0),
                         [](const ::testing::TestParamInfo<double>& param_info)
                         { return fmt::format("theta{}deg", static_cast<int>(param_info.param)); });

} // namespace
