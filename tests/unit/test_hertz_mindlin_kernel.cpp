/// \file
/// Direct tests of the Hertz-Mindlin (no slip) kernel physics::HertzMindlin::evaluate against the
/// closed-form EDEM equations (Altair EDEM help, "Hertz-Mindlin (no slip)"; Hertz 1882; Mindlin
/// 1949; Tsuji et al. 1992). Every expected value is computed here from those formulas, never by
/// calling the kernel's helpers. Tolerances are relative and stated at each assertion.

#include "physics/contact/hertz_mindlin.hpp"
#include "physics/materials.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <numbers>

namespace
{

using stalkdem::Vec3;
using stalkdem::physics::ContactInput;
using stalkdem::physics::ContactResult;
using stalkdem::physics::HertzMindlin;
using stalkdem::physics::PairProperties;

/// 2 sqrt(5/6): the damping prefactor of EDEM's Hertz-Mindlin (EDEM help; Tsuji et al. 1992).
const double kTwoSqrtFiveSixths = 2.0 * std::sqrt(5.0 / 6.0);

/// Two glass spheres, R = 10 mm (Chung & Ooi 2011 test 1 values: E = 48 GPa, nu = 0.2,
/// rho = 2800 kg/m^3), mixed by hand: E* = E / (2 (1 - nu^2)), G* = E / (4 (2 - nu)(1 + nu)),
/// R* = R/2, m* = m/2.
PairProperties glassPair(double beta, double friction, double rolling)
{
    const double youngs = 4.8e10, nu = 0.2, rho = 2800.0, radius = 0.010;
    const double mass = rho * 4.0 / 3.0 * std::numbers::pi * radius * radius * radius;
    PairProperties p;
    p.eff_youngs = youngs / (2.0 * (1.0 - nu * nu));
    p.eff_shear = youngs / (2.0 * 2.0 * (2.0 - nu) * (1.0 + nu));
    p.eff_radius = 0.5 * radius;
    p.eff_mass = 0.5 * mass;
    p.beta = beta;
    p.friction = friction;
    p.rolling_friction = rolling;
    return p;
}

/// A contact with normal along a tilted unit vector (not a coordinate axis, so component mixing
/// errors show) and the given overlap and relative velocity.
ContactInput contact(double overlap, const Vec3& rel_velocity)
{
    ContactInput in;
    in.normal = Vec3(1.0, 2.0, -0.5).normalized();
    in.overlap = overlap;
    in.rel_velocity = rel_velocity;
    in.omega_i = Vec3::Zero();
    in.omega_j = Vec3::Zero();
    in.arm_i = 0.010 - 0.5 * overlap;
    in.arm_j = 0.010 - 0.5 * overlap;
    in.dt = 1e-7;
    return in;
}

/// Hertz (1882): F_n = 4/3 E* sqrt(R*) delta^(3/2).
double hertzForce(const PairProperties& p, double delta)
{
    return 4.0 / 3.0 * p.eff_youngs * std::sqrt(p.eff_radius) * std::pow(delta, 1.5);
}

/// Mindlin (1949) as in EDEM: S_t = 8 G* sqrt(R* delta).
double tangentialStiffness(const PairProperties& p, double delta)
{
    return 8.0 * p.eff_shear * std::sqrt(p.eff_radius * delta);
}

/// A unit vector perpendicular to n.
Vec3 tangentOf(const Vec3& n)
{
    return n.cross(Vec3::UnitX()).normalized();
}

TEST(HertzMindlinKernel, ElasticNormalForceIsHertz)
{
    const PairProperties p = glassPair(0.0, 0.35, 0.0);
    for (double delta : {1e-9, 1e-7, 1e-5, 2.74e-4, 1e-3})
    {
        // Approaching and separating normal velocities: with beta = 0 neither may change F_n.
        for (double vn : {-20.0, 0.0, 3.0})
        {
            ContactInput in = contact(delta, Vec3::Zero());
            in.rel_velocity = vn * in.normal;
            const ContactResult r = HertzMindlin::evaluate(p, in, Vec3::Zero());
            const double expected = hertzForce(p, delta);
            // Tolerance 1e-12 relative: the kernel evaluates the same closed form in a different
            // order (2/3 S_n delta), so only round-off may differ.
            EXPECT_NEAR(r.normal_force, expected, 1e-12 * expected) << "delta " << delta;
            // The force on i is repulsive, along -n, and has no tangential part.
            EXPECT_NEAR((r.force + expected * in.normal).norm(), 0.0, 1e-12 * expected);
        }
    }
}

TEST(HertzMindlinKernel, RestitutionOneGivesNoDamping)
{
    // e = 1: beta = ln e / sqrt(ln^2 e + pi^2) = 0 (Tsuji et al. 1992 / EDEM), exactly.
    EXPECT_EQ(stalkdem::physics::dampingBeta(1.0), 0.0);
    const PairProperties p = glassPair(stalkdem::physics::dampingBeta(1.0), 1e6, 0.0);
    const double delta = 1e-4;
    const Vec3 n = contact(delta, Vec3::Zero()).normal;
    const Vec3 t = tangentOf(n);
    // Large friction so nothing slides: the tangential force must be the pure spring
    // -S_t (v_t dt) on j, with no velocity-proportional part in either direction.
    const Vec3 v = -7.0 * n + 2.5 * t;
    ContactInput in = contact(delta, v);
    const ContactResult r = HertzMindlin::evaluate(p, in, Vec3::Zero());
    const double fn = hertzForce(p, delta);
    const Vec3 ft_on_j = -tangentialStiffness(p, delta) * (2.5 * t * in.dt);
    const Vec3 expected_on_i = -fn * n - ft_on_j;
    // Tolerance 1e-12 relative to |F|: round-off only.
    EXPECT_NEAR((r.force - expected_on_i).norm(), 0.0, 1e-12 * expected_on_i.norm());
    EXPECT_NEAR(r.normal_force, fn, 1e-12 * fn);
    EXPECT_EQ(r.dissipated, 0.0);
}

TEST(HertzMindlinKernel, NormalDampingMatchesEdemFormula)
{
    const double e = 0.5;
    const double beta =
        std::log(e) / std::sqrt(std::log(e) * std::log(e) + std::numbers::pi * std::numbers::pi);
    const PairProperties p = glassPair(beta, 0.35, 0.0);
    const double delta = 5e-5, vn = -1.5; // approaching
    ContactInput in = contact(delta, Vec3::Zero());
    in.rel_velocity = vn * in.normal;
    const ContactResult r = HertzMindlin::evaluate(p, in, Vec3::Zero());
    // EDEM: F_n^d = -2 sqrt(5/6) beta sqrt(S_n m*) v_n with S_n = 2 E* sqrt(R* delta). With
    // beta < 0 and v_n < 0 on approach (n from i to j), the damping adds to the repulsion:
    // F = F_n + 2 sqrt(5/6) |beta| sqrt(S_n m*) |v_n|.
    const double sn = 2.0 * p.eff_youngs * std::sqrt(p.eff_radius * delta);
    const double damping = -kTwoSqrtFiveSixths * beta * std::sqrt(sn * p.eff_mass) * (-vn);
    const double expected = hertzForce(p, delta) + damping;
    ASSERT_GT(damping, 0.0); // approach: damping adds to the repulsion
    // Tolerance 1e-12 relative: round-off only.
    EXPECT_NEAR(r.normal_force, expected, 1e-12 * expected);
}

TEST(HertzMindlinKernel, CoulombCapLimitsTangentialForce)
{
    const double mu = 0.35;
    const double delta = 1e-4;
    for (double beta : {0.0, -0.2155}) // e = 1 and e ~ 0.5: the cap holds with damping too
    {
        const PairProperties p = glassPair(beta, mu, 0.0);
        ContactInput in = contact(delta, Vec3::Zero());
        const Vec3 n = in.normal;
        const Vec3 t = tangentOf(n);
        // A spring stretched 1 mm: S_t * 1 mm is ~ 8 * 1e10 * 7e-4 * 1e-3 = 6e4 N >> mu F_n.
        const Vec3 history = 1e-3 * t;
        in.rel_velocity = 0.3 * t.cross(n); // some tangential sliding velocity off the spring axis
        const ContactResult r = HertzMindlin::evaluate(p, in, history);
        const double fn = r.normal_force;
        const Vec3 ft_on_i = r.force + fn * n; // remove the normal part (force on i = -fn n + ft)
        // Tolerance 1e-12 relative: the kernel rescales to exactly mu F_n.
        EXPECT_NEAR(ft_on_i.norm(), mu * fn, 1e-12 * mu * fn) << "beta " << beta;
        EXPECT_NEAR(ft_on_i.dot(n), 0.0, 1e-12 * fn);
        // The force on i acts along the stretched spring (j displaced by +history pulls i along).
        EXPECT_GT(ft_on_i.dot(t), 0.99 * mu * fn);
        if (beta == 0.0)
        {
            // Without damping the reset spring alone carries mu F_n: |S_t d| = mu F_n.
            const double spring = tangentialStiffness(p, delta) * r.tangential_disp.norm();
            EXPECT_NEAR(spring, mu * fn, 1e-12 * mu * fn);
            EXPECT_GT(r.dissipated, 0.0); // slip dissipates the spring energy above the cap
        }
    }
}

TEST(HertzMindlinKernel, HistoryRotatesIntoTangentPlaneKeepingLength)
{
    const PairProperties p = glassPair(0.0, 1e6, 0.0); // no slip, no damping
    const double delta = 1e-4;
    ContactInput in = contact(delta, Vec3::Zero()); // no new tangential motion this step
    const Vec3 n = in.normal;
    // History of the previous step: tangent to an older normal, so it now has a normal part.
    const Vec3 old_n = (n + Vec3(0.05, -0.02, 0.03)).normalized();
    const Vec3 history = 2e-6 * tangentOf(old_n);
    ASSERT_GT(std::abs(history.normalized().dot(n)), 1e-3); // really out of plane
    const ContactResult r = HertzMindlin::evaluate(p, in, history);
    // Tolerances: normal component below 1e-15 of the length (round-off of a projection);
    // length equal to 1e-14 relative (a square root of ratios).
    EXPECT_NEAR(r.tangential_disp.dot(n), 0.0, 1e-15 * history.norm());
    EXPECT_NEAR(r.tangential_disp.norm(), history.norm(), 1e-14 * history.norm());
    // Direction: the in-plane projection of the old history.
    const Vec3 projected = (history - history.dot(n) * n).normalized();
    EXPECT_NEAR((r.tangential_disp.normalized() - projected).norm(), 0.0, 1e-14);
    // And the tangential force is the spring on that rotated history: F_t(on i) = +S_t d.
    const Vec3 ft_on_i = r.force + r.normal_force * n;
    const Vec3 expected = tangentialStiffness(p, delta) * r.tangential_disp;
    EXPECT_NEAR((ft_on_i - expected).norm(), 0.0, 1e-12 * expected.norm());
}

TEST(HertzMindlinKernel, RollingTorqueOpposesSpin)
{
    const double mu_r = 0.05;
    const PairProperties p = glassPair(0.0, 0.35, mu_r);
    const double delta = 1e-4;
    ContactInput in = contact(delta, Vec3::Zero()); // no sliding: only the rolling torque acts
    in.omega_i = Vec3(3.0, -1.0, 2.0);
    in.omega_j = Vec3(-0.5, 0.25, 4.0);
    const ContactResult r = HertzMindlin::evaluate(p, in, Vec3::Zero());
    const double fn = hertzForce(p, delta);
    // EDEM rolling friction: tau_i = -mu_r F_n R_i omega_i / |omega_i|, R_i = contact arm.
    const Vec3 expected_i = -mu_r * fn * in.arm_i * in.omega_i.normalized();
    const Vec3 expected_j = -mu_r * fn * in.arm_j * in.omega_j.normalized();
    // Tolerance 1e-12 relative: round-off only.
    EXPECT_NEAR((r.torque_i - expected_i).norm(), 0.0, 1e-12 * expected_i.norm());
    EXPECT_NEAR((r.torque_j - expected_j).norm(), 0.0, 1e-12 * expected_j.norm());
    EXPECT_NEAR(r.torque_i.norm(), mu_r * fn * in.arm_i, 1e-12 * mu_r * fn * in.arm_i);
    EXPECT_LT(r.torque_i.dot(in.omega_i), 0.0);
    EXPECT_LT(r.torque_j.dot(in.omega_j), 0.0);
    // No spin, no rolling torque (EDEM's torque is directional, undefined at omega = 0).
    in.omega_i = Vec3::Zero();
    const ContactResult still = HertzMindlin::evaluate(p, in, Vec3::Zero());
    EXPECT_EQ(still.torque_i.norm(), 0.0);
}

TEST(HertzMindlinKernel, TangentialSpringTorqueUsesArm)
{
    // Below the cap the tangential force F_t = S_t v_t dt acts at the contact point, so
    // tau_i = arm_i n x F_t(on i) (lever arm times force, Mindlin 1949 / EDEM).
    const PairProperties p = glassPair(0.0, 1e6, 0.0);
    const double delta = 1e-4;
    ContactInput in = contact(delta, Vec3::Zero());
    const Vec3 n = in.normal;
    const Vec3 t = tangentOf(n);
    in.rel_velocity = 0.8 * t; // j's surface moves along +t relative to i
    const ContactResult r = HertzMindlin::evaluate(p, in, Vec3::Zero());
    const Vec3 ft_on_i = tangentialStiffness(p, delta) * 0.8 * in.dt * t;
    const Vec3 tau_i = in.arm_i * n.cross(ft_on_i);
    EXPECT_NEAR((r.torque_i - tau_i).norm(), 0.0, 1e-12 * tau_i.norm());
    // Tangential elastic energy 1/2 S_t d^2 plus Hertz 2/5 F_n delta (Johnson 1985).
    const double d = 0.8 * in.dt;
    const double energy =
        0.5 * tangentialStiffness(p, delta) * d * d + 0.4 * hertzForce(p, delta) * delta;
    EXPECT_NEAR(r.elastic_energy, energy, 1e-12 * energy);
}

} // namespace
