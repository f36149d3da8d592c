/// \file
/// Chung & Ooi (2011) benchmark test 1 (Granular Matter 13, 643-656): elastic head-on impact of
/// two identical spheres, R = 10 mm, v = +/-10 m/s, e = 1, mu = 0.35, for glass and limestone.
/// Maximum overlap, maximum normal force and contact duration must match Hertz theory
/// (Johnson, Contact Mechanics 1985, sec. 11.4):
///   delta_max = (15 m* v^2 / (16 E* sqrt(R*)))^(2/5)
///   F_max     = 4/3 E* sqrt(R*) delta_max^(3/2)
///   t_c       = 2.868 (m*^2 / (E*^2 R* v))^(1/5)       (v = relative approach speed, 20 m/s;
///                                                       2.868 evaluated exactly, = 2.86827)
/// with E*, R*, m* mixed here from the material constants. Tolerance 0.5 % on each quantity.
/// The simulation is built from deck text through deck::parseDeck, like a user run; the shipped
/// CLI decks runs/verification/chung_ooi/{glass,limestone}.toml are checked the same way.

#include "deck/deck.hpp"
#include "sim/simulation.hpp"

#include <fmt/format.h>
#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <iostream>
#include <numbers>
#include <sstream>
#include <string>

namespace
{

struct Material
{
    const char* name;
    double youngs; ///< Pa
    double poisson;
    double density; ///< kg/m^3
};

// Chung & Ooi (2011), table for test 1.
constexpr Material kGlass{"glass", 4.8e10, 0.20, 2800.0};
constexpr Material kLimestone{"limestone", 2.0e10, 0.25, 2500.0};
constexpr double kRadius = 0.010; ///< m
constexpr double kSpeed = 10.0;   ///< m/s, each sphere; relative approach speed 20 m/s
constexpr double kTolerance = 5e-3;

struct HertzPrediction
{
    double delta_max, f_max, t_c;
};

/// The 2.868 of the contact time, exactly: 2 (15/16)^(2/5) integral_0^1 (1 - x^(5/2))^(-1/2) dx
/// = 2 (15/16)^(2/5) (2/5) Gamma(2/5) Gamma(1/2) / Gamma(9/10) = 2.86827 (Johnson 1985, 11.4).
/// Using the rounded 2.868 would put a 9e-5 bias into the contact-time error.
double contactTimeCoefficient()
{
    return 2.0 * std::pow(15.0 / 16.0, 0.4) * 0.4 * std::tgamma(0.4) * std::tgamma(0.5) /
           std::tgamma(0.9);
}

/// Hertz theory for two identical spheres (formulas in the file header); `e_star_override`
/// > 0 is the pair's E* instead of the one mixed from the material.
HertzPrediction hertz(const Material& m, double e_star_override = 0.0)
{
    const double e_star = e_star_override > 0
                              ? e_star_override
                              : 1.0 / (2.0 * (1.0 - m.poisson * m.poisson) / m.youngs);
    const double r_star = 1.0 / (2.0 / kRadius);
    const double mass = m.density * 4.0 / 3.0 * std::numbers::pi * std::pow(kRadius, 3);
    const double m_star = 1.0 / (2.0 / mass);
    const double v = 2.0 * kSpeed;
    HertzPrediction h;
    h.delta_max = std::pow(15.0 * m_star * v * v / (16.0 * e_star * std::sqrt(r_star)), 0.4);
    h.f_max = 4.0 / 3.0 * e_star * std::sqrt(r_star) * std::pow(h.delta_max, 1.5);
    h.t_c =
        contactTimeCoefficient() * std::pow(m_star * m_star / (e_star * e_star * r_star * v), 0.2);
    return h;
}

/// Rayleigh time step pi R sqrt(rho/G) / (0.1631 nu + 0.8766) (Ning & Thornton; Li et al. 2005).
double rayleighStep(const Material& m)
{
    const double shear = m.youngs / (2.0 * (1.0 + m.poisson));
    return std::numbers::pi * kRadius * std::sqrt(m.density / shear) /
           (0.1631 * m.poisson + 0.8766);
}

/// The deck a user would write; gap 10 um between the surfaces at t = 0.
std::string deckText(const Material& m, double dt)
{
    const double x = kRadius + 5e-6;
    return fmt::format(R"(
[simulation]
dt = {dt:.17g}
duration = 1e-4

[[materials]]
name = "{name}"
youngs_modulus = {E:.17g}
poisson_ratio = {nu:.17g}
density = {rho:.17g}

[[interactions]]
materials = ["{name}", "{name}"]
restitution = 1.0
friction = 0.35

[[particle]]
material = "{name}"
radius = {r:.17g}
position = [{mx:.17g}, 0.0, 0.0]
velocity = [{v:.17g}, 0.0, 0.0]

[[particle]]
material = "{name}"
radius = {r:.17g}
position = [{x:.17g}, 0.0, 0.0]
velocity = [{mv:.17g}, 0.0, 0.0]
)",
                       fmt::arg("dt", dt), fmt::arg("name", m.name), fmt::arg("E", m.youngs),
                       fmt::arg("nu", m.poisson), fmt::arg("rho", m.density),
                       fmt::arg("r", kRadius), fmt::arg("x", x), fmt::arg("mx", -x),
                       fmt::arg("v", kSpeed), fmt::arg("mv", -kSpeed));
}

struct Measured
{
    double delta_max = 0, f_max = 0, t_c = 0;
};

/// Steps until the pair has touched and separated again; reads sim.pairProbe(1, 2) after each
/// step. Contact duration: the two zero crossings of the overlap, each found by linear
/// interpolation between the steps around it.
Measured runImpact(stalkdem::Simulation& sim, std::int64_t max_steps)
{
    Measured out;
    double t_prev = sim.time();
    double o_prev = sim.pairProbe(1, 2)->overlap;
    double t_start = NAN;
    for (std::int64_t s = 0; s < max_steps; ++s)
    {
        sim.step();
        const stalkdem::PairProbe pr = *sim.pairProbe(1, 2);
        const double t = sim.time();
        if (o_prev <= 0.0 && pr.overlap > 0.0)
            t_start = t_prev + (0.0 - o_prev) * (t - t_prev) / (pr.overlap - o_prev);
        if (std::isfinite(t_start))
        {
            out.delta_max = std::max(out.delta_max, pr.overlap);
            out.f_max = std::max(out.f_max, pr.normal_force);
            if (o_prev > 0.0 && pr.overlap <= 0.0)
            {
                const double t_end = t_prev + (0.0 - o_prev) * (t - t_prev) / (pr.overlap - o_prev);
                out.t_c = t_end - t_start;
                return out;
            }
        }
        t_prev = t;
        o_prev = pr.overlap;
    }
    ADD_FAILURE() << "the contact did not end within " << max_steps << " steps";
    return out;
}

void checkAgainstHertz(const Material& m, const stalkdem::deck::Deck& deck,
                       double e_star_override = 0.0)
{
    // The deck must describe the benchmark whose theory we compute from the constants above.
    const stalkdem::MaterialSpec& spec = deck.setup.materials.at(0);
    ASSERT_EQ(spec.youngs_modulus, m.youngs);
    ASSERT_EQ(spec.poisson_ratio, m.poisson);
    ASSERT_EQ(spec.density, m.density);
    ASSERT_EQ(deck.setup.particles.size(), 2u);
    ASSERT_DOUBLE_EQ(deck.setup.particles.radius[0], kRadius);
    ASSERT_DOUBLE_EQ(deck.setup.particles.radius[1], kRadius);
    ASSERT_DOUBLE_EQ((deck.setup.particles.velocity[1] - deck.setup.particles.velocity[0]).norm(),
                     2.0 * kSpeed);
    // Chung & Ooi / Yade protocol: dt at most 1 % of the Rayleigh step.
    ASSERT_LE(deck.setup.dt, 0.01 * rayleighStep(m) * (1.0 + 1e-12));

    stalkdem::Simulation sim(deck.setup);
    const HertzPrediction h = hertz(m, e_star_override);
    const Measured got = runImpact(sim, std::llround(3.0 * h.t_c / deck.setup.dt) + 1000);
    const double err_d = got.delta_max / h.delta_max - 1.0;
    const double err_f = got.f_max / h.f_max - 1.0;
    const double err_t = got.t_c / h.t_c - 1.0;
    std::cout << fmt::format("CHUNG-OOI TEST 1 {:9s} dt = {:.4g} s = {:.4f} Rayleigh\n"
                             "  delta_max {:.6g} m (Hertz {:.6g}, error {:+.3e})\n"
                             "  F_max     {:.6g} N (Hertz {:.6g}, error {:+.3e})\n"
                             "  t_c       {:.6g} s (Hertz {:.6g}, error {:+.3e})\n",
                             m.name, deck.setup.dt, deck.setup.dt / rayleighStep(m), got.delta_max,
                             h.delta_max, err_d, got.f_max, h.f_max, err_f, got.t_c, h.t_c, err_t);
    // Tolerance 0.5 % relative on each quantity (the brief; Kratos accepts 5 %).
    EXPECT_NEAR(got.delta_max, h.delta_max, kTolerance * h.delta_max);
    EXPECT_NEAR(got.f_max, h.f_max, kTolerance * h.f_max);
    EXPECT_NEAR(got.t_c, h.t_c, kTolerance * h.t_c);
}

std::string readFile(const std::string& path)
{
    std::ifstream in(path);
    EXPECT_TRUE(in.good()) << "cannot open " << path;
    std::stringstream buf;
    buf << in.rdbuf();
    return buf.str();
}

TEST(ChungOoiTest1, HertzTheoryValuesAreThePublishedOnes)
{
    // Guard on the formulas above: Chung & Ooi's tabulated Hertz values (gap-methods guide,
    // sec. 4.1): glass 274 um, 10.70 kN, 40.3 us; limestone 368 um, 7.11 kN, 54.2 us, to the
    // printed digits (0.3 %).
    const HertzPrediction g = hertz(kGlass), l = hertz(kLimestone);
    EXPECT_NEAR(g.delta_max, 274e-6, 0.003 * 274e-6);
    EXPECT_NEAR(g.f_max, 10.70e3, 0.003 * 10.70e3);
    EXPECT_NEAR(g.t_c, 40.3e-6, 0.003 * 40.3e-6);
    EXPECT_NEAR(l.delta_max, 368e-6, 0.003 * 368e-6);
    EXPECT_NEAR(l.f_max, 7.11e3, 0.003 * 7.11e3);
    EXPECT_NEAR(l.t_c, 54.2e-6, 0.003 * 54.2e-6);
    // The exact coefficient rounds to the textbook 2.868 (half a unit in the last digit).
    EXPECT_NEAR(contactTimeCoefficient(), 2.868, 5e-4);
}

TEST(ChungOoiTest1, GlassSpheresMatchHertz)
{
    const double dt = 0.01 * rayleighStep(kGlass);
    checkAgainstHertz(kGlass, stalkdem::deck::parseDeck(deckText(kGlass, dt), "glass-test1"));
}

TEST(ChungOoiTest1, LimestoneSpheresMatchHertz)
{
    const double dt = 0.01 * rayleighStep(kLimestone);
    checkAgainstHertz(kLimestone,
                      stalkdem::deck::parseDeck(deckText(kLimestone, dt), "limestone-test1"));
}

TEST(ChungOoiTest1, ShippedGlassDeckMatchesHertz)
{
    const std::string path = STALKDEM_SOURCE_DIR "/runs/verification/chung_ooi/glass.toml";
    checkAgainstHertz(kGlass, stalkdem::deck::parseDeck(readFile(path), path));
}

TEST(ChungOoiTest1, ShippedLimestoneDeckMatchesHertz)
{
    const std::string path = STALKDEM_SOURCE_DIR "/runs/verification/chung_ooi/limestone.toml";
    checkAgainstHertz(kLimestone, stalkdem::deck::parseDeck(readFile(path), path));
}

/// The glass deck with the pair's E* and G* given in its [[interactions]] row.
std::string overrideDeck(double e_star, double g_star)
{
    std::string text = deckText(kGlass, 0.01 * rayleighStep(kGlass));
    const std::string row = "friction = 0.35\n";
    return text.replace(text.find(row), row.size(),
                        row + fmt::format("effective_youngs_modulus = {:.17g}\n"
                                          "effective_shear_modulus = {:.17g}\n",
                                          e_star, g_star));
}

TEST(ChungOoiTest1, PairModuliOverrideGiveTheirHertzContact)
{
    // E* = 1e10 Pa instead of the 2.5e10 Pa of glass on glass: the impact follows Hertz with
    // the given E* (the glass prediction is 20 % off in t_c, so mixing the materials fails).
    checkAgainstHertz(kGlass, stalkdem::deck::parseDeck(overrideDeck(1e10, 4e9), "override"), 1e10);
}

TEST(ChungOoiTest1, StiffPairOverrideBoundsTheRayleighStep)
{
    // A particle of modulus E* (1 - nu^2) against a rigid partner has this E*: its Rayleigh
    // step bounds the report when it is below the material's own.
    const double e_star = 1e11;
    const auto deck = stalkdem::deck::parseDeck(overrideDeck(e_star, 4e10), "stiff");
    const stalkdem::Simulation sim(deck.setup);
    const Material stiff{"stiff", e_star * (1 - kGlass.poisson * kGlass.poisson), kGlass.poisson,
                         kGlass.density};
    EXPECT_NEAR(sim.timeStepReport().rayleigh, rayleighStep(stiff), 1e-12 * rayleighStep(stiff));
    EXPECT_LT(rayleighStep(stiff), rayleighStep(kGlass));
    // A softer override leaves the material's own step.
    const auto soft = stalkdem::deck::parseDeck(overrideDeck(1e10, 4e9), "soft");
    EXPECT_NEAR(stalkdem::Simulation(soft.setup).timeStepReport().rayleigh, rayleighStep(kGlass),
                1e-12 * rayleighStep(kGlass));
}

TEST(ChungOoiTest1, PairModuliOverrideNeedsBoth)
{
    std::string text = overrideDeck(1e10, 4e9);
    const std::string key = "effective_shear_modulus";
    text.replace(text.find(key), key.size(), "effective_shear_moduluz"); // E* alone
    try
    {
        (void)stalkdem::deck::parseDeck(text, "both.toml");
        ADD_FAILURE() << "a lone effective_youngs_modulus was accepted";
    }
    catch (const std::exception& e)
    {
        const std::string m = e.what();
        EXPECT_NE(m.find("give both effective_youngs_modulus and effective_shear_modulus"),
                  std::string::npos)
            << m;
        EXPECT_NE(m.find("both.toml"), std::string::npos) << m;
    }
}

} // namespace
