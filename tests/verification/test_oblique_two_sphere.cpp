/// \file
/// Oblique impact of two identical spheres in gross sliding (the two-sphere form of Chung &
/// Ooi 2011 test 4: aluminium oxide, E = 380 GPa, nu = 0.23, rho = 4000 kg/m^3, R = 2.5 mm,
/// mu = 0.092). Sphere 1 moves at |v| = 3.9 m/s at angle theta to the line of centres (x);
/// sphere 2 is at rest. e = 1 (no damping), so the normal impulse is known exactly.
///
/// Rigid-body impulse solution (e.g. Brach 1991, Classical Impact Theory; Chung & Ooi sec. 3.4
/// for the wall case), with m* = m/2, v_n = v cos theta, v_t = v sin theta:
///   normal impulse  J_n = m* (1 + e) v_n,   tangential impulse J_t = mu J_n (sliding)
///   sphere 1: v_y' = v_t - J_t/m,  sphere 2: v_y' = J_t/m
///   both:     omega_z' = -J_t R / I,  I = 2/5 m R^2
/// The contact slides throughout while the slip speed v_t - 7 J_t / m stays > 0 (the relative
/// contact-point velocity changes by J_t (2/m + 2 R^2/I) = 7 J_t/m), i.e. tan theta >
/// 3.5 mu (1 + e), theta > 32.8 deg. As in the wall test, the simulation applies friction at the
/// lever arm R - delta/2 rather than R; the force-weighted mean overlap of an elastic Hertz
/// impact is B(7/5, 1/2)/B(1, 1/2) delta_max = 0.8176 delta_max, which gives the corrected spin.
/// Unlike a wall, the line of centres turns while the spheres slide past each other: by about
/// v_t t_c / 2R (0.1 to 0.3 deg here), so part of the normal impulse appears along y in the
/// global frame (2.6 % of sphere 2's y velocity at 45 deg). The rigid-body solution is for an
/// instantaneous impact, so impulses are compared in the mean contact frame, n_mid =
/// normalise(n_start + n_end), and at a low speed (0.2 m/s, as in Chung & Ooi tests 6-8) the
/// turning angle, proportional to v^(4/5), is below 0.03 deg. At 3.9 m/s the impulses are also
/// integrated in the instantaneous contact frame, where sliding means J_t = mu J_n exactly.
/// Tolerances: 1 % on the rebound velocities and spin against rigid-body theory at 0.2 m/s;
/// 1e-9 on J_t / (mu J_n) - 1 in the contact frame; 1e-9 on total linear momentum.

#include "deck/deck.hpp"
#include "sim/simulation.hpp"

#include <fmt/format.h>
#include <gtest/gtest.h>

#include <cmath>
#include <numbers>

namespace
{

constexpr double kE = 3.8e11, kNu = 0.23, kRho = 4000.0; // Chung & Ooi (2011), Al oxide
constexpr double kRadius = 2.5e-3, kFriction = 0.092;

std::string deckText(double vx, double vy, double dt)
{
    return fmt::format(R"(
[simulation]
dt = {dt:.17g}
duration = 1e-3
[[materials]]
name = "al_oxide"
youngs_modulus = {E:.17g}
poisson_ratio = {nu:.17g}
density = {rho:.17g}
[[interactions]]
materials = ["al_oxide", "al_oxide"]
restitution = 1.0
friction = {mu:.17g}
[[particle]]
material = "al_oxide"
radius = {r:.17g}
position = [0.0, 0.0, 0.0]
velocity = [{vx:.17g}, {vy:.17g}, 0.0]
[[particle]]
material = "al_oxide"
radius = {r:.17g}
position = [{x2:.17g}, 0.0, 0.0]
)",
                       fmt::arg("dt", dt), fmt::arg("E", kE), fmt::arg("nu", kNu),
                       fmt::arg("rho", kRho), fmt::arg("mu", kFriction), fmt::arg("r", kRadius),
                       fmt::arg("vx", vx), fmt::arg("vy", vy), fmt::arg("x2", 2 * kRadius + 1e-6));
}

class ObliqueTwoSphere : public ::testing::TestWithParam<std::pair<double, double>>
{
};

TEST_P(ObliqueTwoSphere, GrossSlidingMatchesRigidBodyImpulse)
{
    const double theta = GetParam().first * std::numbers::pi / 180.0;
    const double speed = GetParam().second;
    const double vn = speed * std::cos(theta), vt = speed * std::sin(theta);
    ASSERT_GT(std::tan(theta), 3.5 * kFriction * 2.0); // sliding branch, e = 1

    const double shear = kE / (2.0 * (1.0 + kNu));
    const double rayleigh =
        std::numbers::pi * kRadius * std::sqrt(kRho / shear) / (0.1631 * kNu + 0.8766);
    const auto deck = stalkdem::deck::parseDeck(deckText(vn, vt, 0.01 * rayleigh), "oblique2");
    stalkdem::Simulation sim(deck.setup);
    const auto& p = sim.particles();
    bool touched = false;
    Eigen::Vector3d n_start = Eigen::Vector3d::UnitX();
    double jn_frame = 0, jt_frame = 0;
    for (int s = 0; s < 200000; ++s)
    {
        sim.step();
        const double overlap = 2 * kRadius - (p.position[1] - p.position[0]).norm();
        if (!touched && overlap > 0)
            n_start = (p.position[1] - p.position[0]).normalized();
        if (overlap > 0)
        {
            // Impulse in the instantaneous contact frame (force on sphere 2 = -force on 1).
            const Eigen::Vector3d n = (p.position[1] - p.position[0]).normalized();
            const Eigen::Vector3d f2 = -sim.pairProbe(1, 2)->force;
            jn_frame += f2.dot(n) * sim.dt();
            jt_frame += (f2 - f2.dot(n) * n).norm() * sim.dt();
        }
        touched = touched || overlap > 0;
        if (touched && overlap <= 0)
            break;
    }
    ASSERT_TRUE(touched);

    const double mass = kRho * 4.0 / 3.0 * std::numbers::pi * std::pow(kRadius, 3);
    const double inertia = 0.4 * mass * kRadius * kRadius;
    const double jt = kFriction * 0.5 * mass * 2.0 * vn; // mu m* (1 + e) v_n
    const double omega = -jt * kRadius / inertia;
    // Hertz maximum overlap of the pair (R* = R/2, m* = m/2, E* = E / (2 (1 - nu^2))).
    const double e_star = kE / (2.0 * (1.0 - kNu * kNu));
    const double delta_max =
        std::pow(15.0 * 0.5 * mass * vn * vn / (16.0 * e_star * std::sqrt(0.5 * kRadius)), 0.4);
    const double mean_overlap =
        std::tgamma(1.4) * std::tgamma(0.5) / (2.0 * std::tgamma(1.9)) * delta_max;
    const double omega_arm = omega * (1.0 - 0.5 * mean_overlap / kRadius);
    EXPECT_NEAR(jt_frame / (kFriction * jn_frame), 1.0, 1e-9); // sliding throughout

    // Mean contact frame (header): normal n_mid, tangent t_mid in the x-y plane.
    const Eigen::Vector3d n_end = (p.position[1] - p.position[0]).normalized();
    const Eigen::Vector3d n_mid = (n_start + n_end).normalized();
    const Eigen::Vector3d t_mid = Eigen::Vector3d::UnitZ().cross(n_mid);
    const Eigen::Vector3d v1_in(vn, vt, 0.0);
    const double vt1_out = p.velocity[0].dot(t_mid), vt2_out = p.velocity[1].dot(t_mid);
    const double vt1_theory = v1_in.dot(t_mid) - jt / mass;
    const double jn_sim = mass * p.velocity[1].dot(n_mid), jn_theory = mass * v1_in.dot(n_mid);
    fmt::print("OBLIQUE2 theta = {:4.1f} deg: normal turned {:.3f} deg; v_t1' = {:.6f} (theory "
               "{:.6f}), v_t2' = {:.6f} (theory {:.6f}), J_n/m = {:.6f} (theory {:.6f}), "
               "omega1' = {:.3f}, omega2' = {:.3f} rad/s (theory {:.3f}, with lever arm {:.3f})\n",
               GetParam().first,
               std::acos(std::min(1.0, n_start.dot(n_end))) * 180 / std::numbers::pi, vt1_out,
               vt1_theory, vt2_out, jt / mass, jn_sim / mass, jn_theory / mass,
               p.angular_velocity[0].z(), p.angular_velocity[1].z(), omega, omega_arm);
    if (speed < 1.0) // rigid-body comparison where the line of centres barely turns (header)
    {
        EXPECT_NEAR(vt1_out, vt1_theory, 0.01 * std::abs(vt1_theory));
        EXPECT_NEAR(vt2_out, jt / mass, 0.01 * jt / mass);
        EXPECT_NEAR(jn_sim, jn_theory, 0.01 * jn_theory);
        for (int i = 0; i < 2; ++i)
            EXPECT_NEAR(p.angular_velocity[i].z(), omega, 0.01 * std::abs(omega));
    }
    EXPECT_EQ(p.angular_velocity[0].z(), p.angular_velocity[1].z()); // equal torques, equal I
    // Linear momentum is conserved to round-off.
    const Eigen::Vector3d momentum = mass * (p.velocity[0] + p.velocity[1]);
    EXPECT_NEAR((momentum - mass * Eigen::Vector3d(vn, vt, 0)).norm(), 0.0, 1e-9 * mass * speed);
}

INSTANTIATE_TEST_SUITE_P(ChungOoiTwoSphere, ObliqueTwoSphere,
                         ::testing::Values(std::pair{45.0, 0.2}, std::pair{60.0, 0.2},
                                           std::pair{75.0, 0.2}, std::pair{45.0, 3.9},
                                           std::pair{75.0, 3.9}),
                         [](const auto& param_info)
                         {
                             return fmt::format("theta{}deg_v{}mm_s",
                                                static_cast<int>(param_info.param.first),
                                                static_cast<int>(1000 * param_info.param.second));
                         });

} // namespace
