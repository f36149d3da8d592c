/// \file
/// Coefficient of restitution of EDEM's Hertz-Mindlin damping, two-sphere head-on impacts.
///
/// EDEM's model (Altair EDEM help, "Hertz-Mindlin (no slip)"; Tsuji et al. 1992) gives the normal
/// relative motion of the overlap x(t) as the ODE
///   m* x'' = -4/3 E* sqrt(R*) x^(3/2) - c(x) x',
///   c(x)   = -2 sqrt(5/6) beta sqrt(2 E* sqrt(R* x) m*),  beta = ln e / sqrt(ln^2 e + pi^2),
/// from x = 0, x' = v0 until x returns to 0 (the viscous term is not clamped, so the force may
/// turn attractive near the end, as in EDEM; the ODE stops at x = 0 as the simulation does).
/// This test integrates that ODE itself with RK4 at a very fine step, which gives the exact COR
/// the model produces for an input e, and checks stalkdem against it:
///   - within 0.5 % at the standard dt of this test, 0.5 % of the Rayleigh step;
///   - the deviation from the ODE shrinks when dt is halved twice (dt -> dt/4);
///   - the model's COR is monotone in e.
/// Why 0.5 % and not 1 % of the Rayleigh step (the Chung & Ooi / Yade step of test 1): the
/// damping force uses the half-step velocity of velocity Verlet, an error of first order in dt.
/// At 1 % of the Rayleigh step it reaches -0.50 % for e = 0.1 (exactly the tolerance), so the
/// standard step here is halved; the error at coarser steps (up to 20 % of the Rayleigh step,
/// the range production runs use) is printed as a second table for information.
///
/// Finding (contrary to what we expected): with the viscous term unclamped, as here and in EDEM,
/// the ODE's COR equals the input e to the ODE's accuracy (< 1e-7) for every e tested, so the
/// beta(e) map is exact for this model. The "COR differs from e" result holds for the variant
/// that clamps the total normal force at zero (no attraction); the test integrates that variant
/// too and checks that it differs from e and that stalkdem does not behave like it.
///
/// It prints a table headed "RESTITUTION TABLE" (input, beta, ODE COR, stalkdem at dt, dt/2,
/// dt/4) for the README.

#include "deck/deck.hpp"
#include "sim/simulation.hpp"

#include <fmt/format.h>
#include <gtest/gtest.h>

#include <array>
#include <cmath>
#include <iostream>
#include <numbers>
#include <string>
#include <vector>

namespace
{

// Glass of Chung & Ooi (2011) test 1; spheres R = 10 mm at +/-1 m/s.
constexpr double kYoungs = 4.8e10, kPoisson = 0.20, kDensity = 2800.0;
constexpr double kRadius = 0.010;
constexpr double kSpeed = 1.0;              ///< m/s each; relative approach speed 2 m/s
constexpr double kStandardFraction = 0.005; ///< standard dt / Rayleigh step (see header)
constexpr double kTolerance = 5e-3;         ///< relative, stalkdem vs ODE at the standard dt
constexpr std::array<double, 9> kInputs{0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.7, 0.8, 0.9};

struct Pair
{
    double e_star, r_star, m_star;
};

/// Identical glass spheres: 1/E* = 2 (1 - nu^2)/E, R* = R/2, m* = m/2.
Pair glassPair()
{
    const double mass = kDensity * 4.0 / 3.0 * std::numbers::pi * std::pow(kRadius, 3);
    return {kYoungs / (2.0 * (1.0 - kPoisson * kPoisson)), 0.5 * kRadius, 0.5 * mass};
}

/// Rayleigh time step pi R sqrt(rho/G) / (0.1631 nu + 0.8766) (Ning & Thornton; Li et al. 2005).
double rayleighStep()
{
    const double shear = kYoungs / (2.0 * (1.0 + kPoisson));
    return std::numbers::pi * kRadius * std::sqrt(kDensity / shear) / (0.1631 * kPoisson + 0.8766);
}

/// Exact COR of the damped Hertz ODE in the file header, by classical RK4 with `n_steps` steps
/// per elastic Hertz contact time; the exit velocity is interpolated linearly at x = 0.
/// `clamp_attraction` limits the total normal force to repulsion (the variant EDEM does not use).
double odeRestitution(double e, const Pair& p, double v0, int n_steps,
                      bool clamp_attraction = false)
{
    const double l = std::log(e);
    const double beta = l / std::sqrt(l * l + std::numbers::pi * std::numbers::pi);
    const double k = 4.0 / 3.0 * p.e_star * std::sqrt(p.r_star);
    const double damp = -2.0 * std::sqrt(5.0 / 6.0) * beta; // >= 0
    const auto accel = [&](double x, double u)
    {
        const double xp = std::max(x, 0.0);
        const double c = damp * std::sqrt(2.0 * p.e_star * std::sqrt(p.r_star * xp) * p.m_star);
        const double force = -k * std::pow(xp, 1.5) - c * u; // on the overlap coordinate
        return (clamp_attraction ? std::min(force, 0.0) : force) / p.m_star;
    };
    // Hertz contact time 2.868 (m*^2 / (E*^2 R* v))^(1/5) (Johnson 1985) sets the step.
    const double t_c =
        2.868 * std::pow(p.m_star * p.m_star / (p.e_star * p.e_star * p.r_star * v0), 0.2);
    const double h = t_c / n_steps;
    double x = 0.0, u = v0;
    for (int s = 0; s < 100 * n_steps; ++s)
    {
        const double k1x = u, k1u = accel(x, u);
        const double k2x = u + 0.5 * h * k1u, k2u = accel(x + 0.5 * h * k1x, u + 0.5 * h * k1u);
        const double k3x = u + 0.5 * h * k2u, k3u = accel(x + 0.5 * h * k2x, u + 0.5 * h * k2u);
        const double k4x = u + h * k3u, k4u = accel(x + h * k3x, u + h * k3u);
        const double xn = x + h / 6.0 * (k1x + 2.0 * k2x + 2.0 * k3x + k4x);
        const double un = u + h / 6.0 * (k1u + 2.0 * k2u + 2.0 * k3u + k4u);
        if (s > 0 && xn <= 0.0)
        {
            const double w = x / (x - xn); // fraction of the step where x crosses 0
            return -(u + w * (un - u)) / v0;
        }
        x = xn;
        u = un;
    }
    ADD_FAILURE() << "ODE contact did not end for e = " << e;
    return NAN;
}

std::string deckText(double e, double dt)
{
    const double x = kRadius + 5e-6; // 10 um gap at t = 0
    return fmt::format(R"(
[simulation]
dt = {dt:.17g}
duration = 1e-3

[[materials]]
name = "glass"
youngs_modulus = {E:.17g}
poisson_ratio = {nu:.17g}
density = {rho:.17g}

[[interactions]]
materials = ["glass", "glass"]
restitution = {e:.17g}
friction = 0.35

[[particle]]
material = "glass"
radius = {r:.17g}
position = [{mx:.17g}, 0.0, 0.0]
velocity = [{v:.17g}, 0.0, 0.0]

[[particle]]
material = "glass"
radius = {r:.17g}
position = [{x:.17g}, 0.0, 0.0]
velocity = [{mv:.17g}, 0.0, 0.0]
)",
                       fmt::arg("dt", dt), fmt::arg("E", kYoungs), fmt::arg("nu", kPoisson),
                       fmt::arg("rho", kDensity), fmt::arg("e", e), fmt::arg("r", kRadius),
                       fmt::arg("x", x), fmt::arg("mx", -x), fmt::arg("v", kSpeed),
                       fmt::arg("mv", -kSpeed));
}

/// COR = -(relative normal velocity after) / (before), after the overlap has returned to <= 0.
double simulatedRestitution(double e, double dt)
{
    const auto deck = stalkdem::deck::parseDeck(deckText(e, dt), fmt::format("cor-{}", e));
    stalkdem::Simulation sim(deck.setup);
    const auto normalVelocity = [&]()
    {
        const auto& p = sim.particles();
        const stalkdem::Vec3 n = (p.position[1] - p.position[0]).normalized();
        return (p.velocity[1] - p.velocity[0]).dot(n);
    };
    const double before = normalVelocity();
    bool touched = false;
    for (std::int64_t s = 0; s < 1000000; ++s)
    {
        sim.step();
        const double overlap = sim.pairProbe(1, 2)->overlap;
        touched = touched || overlap > 0.0;
        if (touched && overlap <= 0.0)
            return -normalVelocity() / before;
    }
    ADD_FAILURE() << "the contact did not end for e = " << e;
    return NAN;
}

struct Row
{
    double input, ode;
    std::array<double, 3> sim; ///< at dt, dt/2, dt/4
};

const std::vector<Row>& table()
{
    static const std::vector<Row> rows = []
    {
        std::vector<Row> out;
        const Pair p = glassPair();
        const double dt = kStandardFraction * rayleighStep();
        for (double e : kInputs)
        {
            Row r{e, odeRestitution(e, p, 2.0 * kSpeed, 400000), {}};
            for (int k = 0; k < 3; ++k)
                r.sim[k] = simulatedRestitution(e, dt / std::pow(2.0, k));
            out.push_back(r);
        }
        return out;
    }();
    return rows;
}

TEST(Restitution, OdeReferenceIsConverged)
{
    // The reference must be far more accurate than the 0.5 % it judges: halving the RK4 step
    // may change it by at most 1e-7 (absolute COR).
    const Pair p = glassPair();
    for (double e : kInputs)
    {
        const double a = odeRestitution(e, p, 2.0 * kSpeed, 200000);
        const double b = odeRestitution(e, p, 2.0 * kSpeed, 400000);
        EXPECT_NEAR(a, b, 1e-7) << "e = " << e;
    }
    // Without damping the ODE is elastic Hertz: COR 1 (to 1e-9).
    EXPECT_NEAR(odeRestitution(1.0 - 1e-15, p, 2.0 * kSpeed, 200000), 1.0, 1e-9);
}

TEST(Restitution, MatchesEdemDampingOde)
{
    const double dt = kStandardFraction * rayleighStep();
    std::cout << fmt::format(
        "RESTITUTION TABLE (glass spheres R = {} m, v = +/-{} m/s; dt = {:.4g} s = {} x Rayleigh)\n"
        "| e input | beta     | COR (ODE) | COR dt   | COR dt/2 | COR dt/4 | err dt    | err dt/4  "
        "|\n"
        "|---------|----------|-----------|----------|----------|----------|-----------|-----------"
        "|\n",
        kRadius, kSpeed, dt, kStandardFraction);
    for (const Row& r : table())
    {
        const double l = std::log(r.input);
        const double beta = l / std::sqrt(l * l + std::numbers::pi * std::numbers::pi);
        std::cout << fmt::format(
            "| {:7.2f} | {:8.5f} | {:9.6f} | {:8.6f} | {:8.6f} | {:8.6f} | {:+9.2e} | {:+9.2e} |\n",
            r.input, beta, r.ode, r.sim[0], r.sim[1], r.sim[2], r.sim[0] / r.ode - 1.0,
            r.sim[2] / r.ode - 1.0);
    }
    for (const Row& r : table())
    {
        // Tolerance 0.5 % relative at the standard dt.
        EXPECT_NEAR(r.sim[0], r.ode, kTolerance * r.ode) << "e = " << r.input;
    }
}

TEST(Restitution, CoarseStepsForInformation)
{
    // Relative COR error of stalkdem against the ODE at the steps production runs use. Printed
    // only; asserted just to be a restitution in (0, 1) that stays within 25 % of the model.
    constexpr std::array<double, 6> kFractions{0.2, 0.1, 0.05, 0.02, 0.01, 0.005};
    std::cout
        << "RESTITUTION TABLE, COARSE STEPS (relative error of stalkdem vs ODE)\n"
           "| e input | 0.2 tR    | 0.1 tR    | 0.05 tR   | 0.02 tR   | 0.01 tR   | 0.005 tR  |\n"
           "|---------|-----------|-----------|-----------|-----------|-----------|-----------|\n";
    const Pair p = glassPair();
    for (double e : kInputs)
    {
        const double ode = odeRestitution(e, p, 2.0 * kSpeed, 100000);
        std::string line = fmt::format("| {:7.2f} |", e);
        for (double f : kFractions)
        {
            const double cor = simulatedRestitution(e, f * rayleighStep());
            line += fmt::format(" {:+9.2e} |", cor / ode - 1.0);
            EXPECT_GT(cor, 0.0);
            EXPECT_LT(cor, 1.0);
            EXPECT_NEAR(cor, ode, 0.25 * ode) << "e = " << e << ", dt = " << f << " tR";
        }
        std::cout << line << "\n";
    }
}

TEST(Restitution, ConvergesToOdeWhenDtIsHalved)
{
    // First-order convergence: halving dt twice (dt -> dt/4) must shrink the deviation from the
    // exact ODE value for every e, unless it is already below 2e-5 (absolute): at that level the
    // deviation is set by where the last step in contact falls relative to x = 0, which varies
    // irregularly with dt (measured: e = 0.8 gives 2e-6 at dt but 8e-6 at dt/4; e = 0.7 gave
    // 2.4e-5 at 0.5 % and 3.0e-5 at 0.25 % of the Rayleigh step). The sum of the deviations over
    // all e must shrink at each single halving.
    constexpr double kFloor = 2e-5;
    std::array<double, 3> total{};
    for (const Row& r : table())
    {
        for (int k = 0; k < 3; ++k)
            total[k] += std::abs(r.sim[k] - r.ode);
        const double coarse = std::abs(r.sim[0] - r.ode);
        const double fine = std::abs(r.sim[2] - r.ode);
        EXPECT_TRUE(fine < coarse || fine < kFloor)
            << "e = " << r.input << ": deviation " << coarse << " at dt but " << fine << " at dt/4";
    }
    EXPECT_LT(total[1], total[0]);
    EXPECT_LT(total[2], total[1]);
    std::cout << fmt::format("sum of |COR - ODE| over e: dt {:.3e}, dt/2 {:.3e}, dt/4 {:.3e}\n",
                             total[0], total[1], total[2]);
}

TEST(Restitution, ModelCorIsMonotoneAndEqualsInput)
{
    const auto& rows = table();
    for (std::size_t i = 1; i < rows.size(); ++i)
    {
        // Strictly increasing in e, for the model (ODE) and for stalkdem at every dt.
        EXPECT_GT(rows[i].ode, rows[i - 1].ode) << "e = " << rows[i].input;
        for (int k = 0; k < 3; ++k)
            EXPECT_GT(rows[i].sim[k], rows[i - 1].sim[k]) << "e = " << rows[i].input;
    }
    // Finding (see the file header): the unclamped model returns the input e; 1e-6 absolute is
    // ten times the ODE's own accuracy.
    for (const Row& r : rows)
        EXPECT_NEAR(r.ode, r.input, 1e-6) << "e = " << r.input;
    // The clamped (no-attraction) variant does not: at e = 0.1 it gives about 0.25. stalkdem must
    // be far from it (it is unclamped like EDEM), which also shows this test can tell them apart.
    const Pair p = glassPair();
    const double clamped = odeRestitution(0.1, p, 2.0 * kSpeed, 200000, true);
    EXPECT_GT(clamped - 0.1, 0.1);
    EXPECT_GT(std::abs(rows[0].sim[0] - clamped), 0.1);
}

} // namespace
