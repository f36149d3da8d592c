/// \file
/// The effects library's bond effects as pure functions (src/physics/effects/), against values
/// worked out here by hand: the stalk's internode coordinate and node distances, each effect's
/// factor at a chosen bond, the Weibull variate's shape (the exponential and Rayleigh
/// distributions have known coefficients of variation) and its sample moments, and the deck
/// errors of [[effects]].

#include "deck/effects_deck.hpp"
#include "physics/effects/effect_models.hpp"
#include "support/deck_error.hpp"
#include "support/stalk_tissue_deck.hpp"

#include <fmt/format.h>
#include <gtest/gtest.h>

#include <cmath>
#include <numbers>
#include <string>

namespace
{

using namespace stalkdem;
using namespace stalkdem::physics;

/// Ten internodes of 100 mm (internode k spans (k-1)/10 .. k/10 m), standing along z from
/// the root at the origin; lower skin 0, upper skin 1, pulp 2.
StalkFrame tenInternodes()
{
    StalkFrame f;
    f.first_gid = 1;
    f.last_gid = 1000;
    f.internode_lengths.assign(10, 0.1);
    f.first_upper_internode = 6;
    f.skin_materials = {0, 1};
    return f;
}

BondSite siteAt(const StalkFrame& f, double s, const Vec3& dir = Vec3::UnitZ(), int ma = 0,
                int mb = 0)
{
    BondSite b;
    b.gid_a = 10;
    b.gid_b = 11;
    b.material_a = ma;
    b.material_b = mb;
    b.position_a = Vec3(0, 0, s) - 2e-3 * dir;
    b.position_b = Vec3(0, 0, s) + 2e-3 * dir;
    b.stalk = &f;
    return b;
}

TEST(StalkFrame, InternodeCoordinateAndNodes)
{
    StalkFrame f;
    f.internode_lengths = {0.1, 0.2};
    EXPECT_NEAR(f.internodeCoordinate(0.05), 1.0, 1e-12); // internode 1's middle
    EXPECT_NEAR(f.internodeCoordinate(0.1), 1.5, 1e-12);  // the node between 1 and 2
    EXPECT_NEAR(f.internodeCoordinate(0.2), 2.0, 1e-12);  // internode 2's middle
    EXPECT_NEAR(f.nodeDistance(0.12), 0.02, 1e-12);
    EXPECT_NEAR(f.nodeDistance(0.29), 0.19, 1e-12); // the tip is not a node
    f.cut_from = 0.07;
    f.origin = Vec3(1, 2, 3);
    EXPECT_NEAR(f.s(Vec3(1, 2, 3.01)), 0.08, 1e-12);
}

TEST(BondEffects, GradientIsOneAtEachZoneMiddleAndFallsTowardsTheTip)
{
    const StalkFrame f = tenInternodes();
    StrengthGradient g;
    g.magnitude = 0.09;
    // Internode 4's middle (s = 0.35 m) is one internode above the lower zone's middle (3).
    BondFactors at4;
    g.apply(siteAt(f, 0.35), at4);
    EXPECT_NEAR(at4.strength, std::exp(-0.09), 1e-12);
    EXPECT_NEAR(at4.stiffness, std::exp(-0.09 * 1.44), 1e-12);
    // Internode 6 (s = 0.55) is two below the upper zone's middle (8): stronger.
    BondFactors at6;
    g.apply(siteAt(f, 0.55), at6);
    EXPECT_NEAR(at6.strength, std::exp(0.18), 1e-12);
    BondFactors at3, at8;
    g.apply(siteAt(f, 0.25), at3);
    g.apply(siteAt(f, 0.75), at8);
    EXPECT_NEAR(at3.strength, 1.0, 1e-12);
    EXPECT_NEAR(at8.strength, 1.0, 1e-12);
}

TEST(BondEffects, NodeZonesActWithinTheirHalfWidthOnly)
{
    const StalkFrame f = tenInternodes();
    NodeZones n;
    n.magnitude = -0.3;
    n.stiffness_ratio = 0.5;
    BondFactors near_node, far_away;
    n.apply(siteAt(f, 0.415), near_node); // 15 mm above node 4 (s = 0.4)
    n.apply(siteAt(f, 0.45), far_away);   // 50 mm from nodes 4 and 5
    EXPECT_DOUBLE_EQ(near_node.strength, 0.7);
    EXPECT_DOUBLE_EQ(near_node.stiffness, 0.85);
    EXPECT_DOUBLE_EQ(far_away.strength, 1.0);
}

TEST(BondEffects, RateFactorIsLogarithmicInTheLoadingRate)
{
    RateDependence r;
    r.magnitude = 0.05;
    r.loading_rate = 100 * r.reference_rate; // two decades faster
    EXPECT_TRUE(r.problem().empty());
    BondFactors f;
    r.apply(BondSite{}, f);
    EXPECT_NEAR(f.strength, 1.10, 1e-12);
    EXPECT_DOUBLE_EQ(f.stiffness, 1.0); // stiffness_ratio 0 by default
    r.loading_rate = 0;
    EXPECT_FALSE(r.problem().empty());
}

TEST(BondEffects, AnisotropyActsOnTransverseSkinBondsOnly)
{
    const StalkFrame f = tenInternodes();
    SkinAnisotropy a;
    a.magnitude = -0.4;
    const double c = std::cos(50.0 * std::numbers::pi / 180); // 50 deg off the axis
    const Vec3 tilted(std::sqrt(1 - c * c), 0, c);
    BondFactors hoop, axial, pulp, tilt;
    a.apply(siteAt(f, 0.3, Vec3::UnitX()), hoop);
    a.apply(siteAt(f, 0.3, Vec3::UnitZ()), axial);
    a.apply(siteAt(f, 0.3, Vec3::UnitX(), 0, 2), pulp); // skin-pulp bond
    a.apply(siteAt(f, 0.3, tilted), tilt);
    EXPECT_DOUBLE_EQ(hoop.strength, 0.6);
    EXPECT_DOUBLE_EQ(hoop.stiffness, 0.6);
    EXPECT_DOUBLE_EQ(axial.strength, 1.0);
    EXPECT_DOUBLE_EQ(pulp.strength, 1.0);
    EXPECT_DOUBLE_EQ(tilt.strength, 0.6);
}

TEST(BondEffects, WeibullShapeMatchesKnownDistributions)
{
    // k = 1 is the exponential distribution (CoV 1); k = 2 the Rayleigh distribution,
    // CoV = sqrt(4 / pi - 1).
    EXPECT_NEAR(WeibullScatter::shapeForCov(1.0), 1.0, 1e-9);
    EXPECT_NEAR(WeibullScatter::shapeForCov(std::sqrt(4 / std::numbers::pi - 1)), 2.0, 1e-9);
}

TEST(BondEffects, WeibullFactorsHaveMeanOneAndTheRequestedScatter)
{
    WeibullScatter w;
    w.magnitude = 0.3;
    w.seed = 7;
    w.prepare();
    double sum = 0, sum2 = 0;
    constexpr int kN = 200000;
    for (int i = 0; i < kN; ++i)
    {
        BondSite b;
        b.gid_a = static_cast<GlobalId>(i / 6 + 1);
        b.gid_b = static_cast<GlobalId>(i + 2);
        BondFactors f;
        w.apply(b, f);
        sum += f.strength;
        sum2 += f.strength * f.strength;
    }
    const double mean = sum / kN, sd = std::sqrt(sum2 / kN - mean * mean);
    // Standard errors: 0.3 / sqrt(2e5) = 7e-4 on the mean, about 1e-3 on the CoV.
    EXPECT_NEAR(mean, 1.0, 4e-3);
    EXPECT_NEAR(sd / mean, 0.3, 5e-3);
    // The same bond gets the same factor whoever forms it; another seed another one.
    BondSite b;
    b.gid_a = 3;
    b.gid_b = 9;
    BondFactors f1, f2, f3;
    w.apply(b, f1);
    w.apply(b, f2);
    w.seed = 8;
    w.apply(b, f3);
    EXPECT_EQ(f1.strength, f2.strength);
    EXPECT_NE(f1.strength, f3.strength);
}

TEST(BondEffects, MoistureScalesEveryBondAlike)
{
    Moisture m;
    m.magnitude = 0.05;
    BondFactors f;
    m.apply(BondSite{}, f);
    EXPECT_DOUBLE_EQ(f.strength, 1 - 4 * 0.05);
    EXPECT_DOUBLE_EQ(f.stiffness, 1 - 2 * 0.05);
    m.magnitude = 0.3; // 1 - 4 * 0.3 < 0
    EXPECT_FALSE(m.problem().empty());
}

TEST(AirDragEffect, ForceOpposesTheRelativeVelocityWithTheQuadraticLaw)
{
    AirDrag a;
    a.magnitude = 0.47;
    const Vec3 f = a.force(2e-3, Vec3::Zero(), Vec3(0, 0, -10));
    // 1/2 rho C_d pi r^2 v^2 upwards
    EXPECT_NEAR(f.z(), 0.5 * 1.204 * 0.47 * std::numbers::pi * 4e-6 * 100, 1e-12);
    EXPECT_DOUBLE_EQ(f.x(), 0.0);
    // A particle moving with swirling air feels nothing.
    a.swirl = 0.5;
    a.rotor_rpm = 600; // 20 pi rad/s about y
    const Vec3 x(0.1, 0, 0);
    const Vec3 u = 0.5 * 20 * std::numbers::pi * Vec3::UnitY().cross(x);
    EXPECT_LT(a.force(2e-3, x, u).norm(), 1e-15);
}

// ---------------------------------------------------------------------------------------------
// Deck errors

std::string stalkDeck(const std::string& effects, double bond_time = 0)
{
    std::string s = "[simulation]\ndt = 1e-7\nsteps = 1\n\n";
    s += test::stalkTissueTables();
    s += fmt::format("[bonding]\ntime = {}\ncontact_radius = \"2.5 mm\"\n"
                     "contact_radius_after = \"3 mm\"\n\n",
                     bond_time);
    s += R"([[stalk]]
radius = "2 mm"
internode_lengths = ["100 mm", "100 mm"]
long_diameters = ["12 mm", "12 mm"]
short_diameters = ["10 mm", "10 mm"]
lower_skin = "lower"
upper_skin = "upper"
pulp = "pith"
first_upper_internode = 2
cut = ["80 mm", "120 mm"]

)";
    return s + effects;
}

std::string errorOf(const std::string& text)
{
    return test::deckErrorOf(text, "effects.toml", ".");
}

TEST(EffectsDeck, BadInputNamesTheKeyAndWhatWasExpected)
{
    const auto expectError = [](const std::string& effects, const std::string& key,
                                const std::string& what, double bond_time = 0)
    {
        const std::string e = errorOf(stalkDeck(effects, bond_time));
        EXPECT_NE(e.find("effects.toml"), std::string::npos) << e;
        EXPECT_NE(e.find(key), std::string::npos) << e;
        EXPECT_NE(e.find(what), std::string::npos) << e;
    };
    expectError("[[effects]]\ntype = \"wind\"\nmagnitude = 1\n", "effects[0].type", "gradient");
    expectError("[[effects]]\ntype = \"rate\"\nmagnitude = 0.05\n", "magnitude", "loading_rate");
    expectError("[[effects]]\ntype = \"nodes\"\n", "magnitude", "magnitude");
    expectError("[[effects]]\ntype = \"nodes\"\nmagnitude = 0.1\nwidth = 1\n", "width", "unknown");
    expectError("[[effects]]\ntype = \"weibull\"\nmagnitude = 0.1\n[[effects]]\ntype = "
                "\"weibull\"\nmagnitude = 0.2\n",
                "effects[1].type", "twice");
    expectError("[[effects]]\ntype = \"gradient\"\nmagnitude = 0.1\n", "type", "time = 0", 1e-3);
    expectError("[[effects]]\ntype = \"feed_speed\"\nmagnitude = 0.1\n", "type", "[feed]");
    expectError("[[effects]]\ntype = \"moisture\"\nmagnitude = 0.5\n", "magnitude", "> 0");
}

TEST(EffectsDeck, CatalogueListsEveryEffect)
{
    const auto list = deck::effectCatalogue();
    for (const char* name : {"gradient", "nodes", "rate", "anisotropy", "weibull", "moisture",
                             "air_drag", "feed_speed"})
    {
        const bool found = std::any_of(list.begin(), list.end(),
                                       [&](const std::string& l)
                                       { return l.rfind(std::string(name) + ":", 0) == 0; });
        EXPECT_TRUE(found) << name;
    }
}

} // namespace
