/// \file
/// buildStalk (src/particles/stalk_builder.hpp) against values computed here, not by the
/// builder: every centre inside the section ellipse shrunk by one radius, no two centres closer
/// than the spacing (brute force over all pairs), the outer ring's count from Ramanujan's
/// perimeter and its equal arc spacing (arc lengths by Simpson's rule in this file), the layer
/// count of a cut, the internode and the linearly interpolated diameters at hand-computed
/// positions, the skin / pulp / lower / upper classification, the particle masses from the
/// real rind and pith areas, the phase seed, and the std::invalid_argument errors; for the
/// hex_core packing, the triangular lattice's density in a large section, the smoothness of
/// the pulp count in small ones and the period of its layer offsets.

#include "particles/stalk_builder.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <map>
#include <numbers>
#include <stdexcept>
#include <vector>

namespace
{

using stalkdem::buildStalk;
using stalkdem::StalkBuild;
using stalkdem::StalkPacking;
using stalkdem::StalkParticle;
using stalkdem::StalkSpec;

constexpr double kPi = std::numbers::pi;
constexpr int kLowerSkin = 0, kUpperSkin = 1, kPulp = 2;

/// Three internodes, tapering, 2 mm spheres at 4 mm: internode 3 is the first upper one.
/// Mid-lengths at 0.048, 0.160 and 0.304 m (on the 4 mm layer grid of a cut from 0.046 m).
StalkSpec taperedSpec()
{
    StalkSpec s;
    s.particle_radius = 2e-3;
    s.spacing = 4e-3;
    s.internode_lengths = {0.096, 0.128, 0.160};
    s.long_diameter = {0.026, 0.022, 0.019};
    s.short_diameter = {0.021, 0.018, 0.016};
    s.first_upper_internode = 3;
    s.lower_skin = kLowerSkin;
    s.upper_skin = kUpperSkin;
    s.pulp = kPulp;
    return s;
}

/// Independent reference of the builder's diameters: linear between the hand-computed
/// internode mid-lengths of taperedSpec(), constant beyond the first and last.
std::pair<double, double> referenceDiameters(double s)
{
    const double mid[3] = {0.048, 0.160, 0.304};
    const double dl[3] = {0.026, 0.022, 0.019}, ds[3] = {0.021, 0.018, 0.016};
    if (s <= mid[0])
        return {dl[0], ds[0]};
    for (int i = 1; i < 3; ++i)
        if (s <= mid[i])
        {
            const double f = (s - mid[i - 1]) / (mid[i] - mid[i - 1]);
            return {dl[i - 1] + f * (dl[i] - dl[i - 1]), ds[i - 1] + f * (ds[i] - ds[i - 1])};
        }
    return {dl[2], ds[2]};
}

/// Internode of taperedSpec() at s (ends at 0.096, 0.224, 0.384 m).
int referenceInternode(double s)
{
    return s < 0.096 ? 1 : (s < 0.224 ? 2 : 3);
}

/// Ramanujan's first approximation of the perimeter of an ellipse (semi-axes a, b).
double ramanujanPerimeter(double a, double b)
{
    return kPi * (3 * (a + b) - std::sqrt((3 * a + b) * (a + 3 * b)));
}

/// Arc length of x = a cos t, y = b sin t from t0 to t1 (Simpson's rule, 2000 panels).
double arcLength(double a, double b, double t0, double t1)
{
    const int n = 2000;
    const double h = (t1 - t0) / n;
    auto f = [&](double t) { return std::hypot(a * std::sin(t), b * std::cos(t)); };
    double sum = f(t0) + f(t1);
    for (int i = 1; i < n; ++i)
        sum += (i % 2 ? 4 : 2) * f(t0 + i * h);
    return sum * h / 3;
}

/// Particles of one layer.
std::vector<StalkParticle> layerOf(const StalkBuild& sb, int layer)
{
    std::vector<StalkParticle> out;
    for (const auto& p : sb.particles)
        if (p.layer == layer)
            out.push_back(p);
    return out;
}

/// Every centre inside the section ellipse (at the layer's own s, from referenceDiameters)
/// shrunk by one radius, so that every sphere is inside the stalk's outer surface.
void expectInsideSections(const StalkSpec& spec, const StalkBuild& sb)
{
    const double r = spec.particle_radius;
    std::size_t checked = 0;
    for (const auto& p : sb.particles)
    {
        const double s = spec.cut_from + r + p.layer * spec.spacing;
        ASSERT_NEAR(p.local.z(), s - spec.cut_from, 1e-12);
        const auto [dl, ds] = referenceDiameters(s);
        const double a = 0.5 * dl * spec.scale_long - r, b = 0.5 * ds * spec.scale_short - r;
        const double q = std::pow(p.local.x() / a, 2) + std::pow(p.local.y() / b, 2);
        EXPECT_LE(q, 1 + 1e-9) << "layer " << p.layer << " ring " << p.ring << " at ("
                               << p.local.x() << ", " << p.local.y() << ")";
        ++checked;
    }
    EXPECT_GT(checked, 0u);
}

/// No two centres closer than the spacing (relative tolerance 1e-9), all pairs.
void expectNoCloserThanSpacing(const StalkSpec& spec, const StalkBuild& sb)
{
    const double d = spec.spacing;
    double closest = 1e300;
    for (std::size_t i = 0; i < sb.particles.size(); ++i)
        for (std::size_t j = i + 1; j < sb.particles.size(); ++j)
            closest = std::min(closest, (sb.particles[i].local - sb.particles[j].local).norm());
    EXPECT_GE(closest, d * (1 - 1e-9)) << "closest pair " << closest << " m";
}

TEST(StalkBuilder, CentresInsideTheShrunkSection)
{
    StalkSpec spec = taperedSpec();
    const StalkBuild sb = buildStalk(spec);
    ASSERT_GT(sb.particles.size(), 1000u);
    expectInsideSections(spec, sb);
    // Also a flattened, scaled stalk with a short axis of only a few particles.
    spec.scale_long = 1.2;
    spec.scale_short = 0.7;
    spec.cut_from = 0.1;
    spec.cut_to = 0.2;
    expectInsideSections(spec, buildStalk(spec));
}

TEST(StalkBuilder, NoTwoCentresCloserThanTheSpacing)
{
    StalkSpec spec = taperedSpec();
    expectNoCloserThanSpacing(spec, buildStalk(spec));
    // A spacing larger than one diameter and a flattened section with a core line.
    spec.spacing = 4.6e-3;
    spec.scale_short = 0.6;
    expectNoCloserThanSpacing(spec, buildStalk(spec));
}

TEST(StalkBuilder, OuterRingCountAndEqualArcSpacing)
{
    const StalkSpec spec = taperedSpec();
    const StalkBuild sb = buildStalk(spec);
    const double r = spec.particle_radius, d = spec.spacing;
    for (int layer : {0, 10, 28, 50, static_cast<int>(sb.layers.size()) - 1})
    {
        const double s = r + layer * d;
        const auto [dl, ds] = referenceDiameters(s);
        const double a = 0.5 * dl - r, b = 0.5 * ds - r;
        std::vector<double> t;
        for (const auto& p : layerOf(sb, layer))
            if (p.ring == 0)
            {
                // On the (a, b) ellipse itself (relative 1e-9): the ring is not shrunk further.
                EXPECT_NEAR(std::pow(p.local.x() / a, 2) + std::pow(p.local.y() / b, 2), 1.0, 1e-9);
                double th = std::atan2(p.local.y() / b, p.local.x() / a);
                t.push_back(th < 0 ? th + 2 * kPi : th);
            }
        const int expected = static_cast<int>(std::floor(ramanujanPerimeter(a, b) / d));
        EXPECT_LE(std::abs(static_cast<int>(t.size()) - expected), 1)
            << "layer " << layer << ": " << t.size() << " particles, Ramanujan gives " << expected;
        ASSERT_GE(t.size(), 3u);
        std::sort(t.begin(), t.end());
        const double perimeter = arcLength(a, b, 0, 2 * kPi);
        const double step = perimeter / static_cast<double>(t.size());
        EXPECT_GE(step, d * (1 - 1e-9)); // the arc step is at least one diameter
        for (std::size_t i = 0; i < t.size(); ++i)
        {
            const double t1 = i + 1 < t.size() ? t[i + 1] : t[0] + 2 * kPi;
            // Tolerance 1e-4 of a step: the builder's arc table is a 1440-segment polygon.
            EXPECT_NEAR(arcLength(a, b, t[i], t1), step, 1e-4 * step)
                << "layer " << layer << " gap " << i;
        }
        // Phase 0: the first particle sits on the +long axis.
        EXPECT_NEAR(t.front(), 0.0, 1e-9);
    }
}

TEST(StalkBuilder, LayerCountOfACut)
{
    StalkSpec spec = taperedSpec();
    const double r = spec.particle_radius, d = spec.spacing;
    for (double length : {0.0517, 0.044, 0.0041, 0.1999})
    {
        spec.cut_from = 0.03;
        spec.cut_to = 0.03 + length;
        const StalkBuild sb = buildStalk(spec);
        const int expected = static_cast<int>(std::floor((length - 2 * r) / d + 1e-9)) + 1;
        ASSERT_EQ(static_cast<int>(sb.layers.size()), expected) << "cut length " << length;
        for (int k = 0; k < expected; ++k)
            EXPECT_NEAR(sb.layers[k].s, 0.03 + r + k * d, 1e-12);
        int max_layer = 0;
        for (const auto& p : sb.particles)
            max_layer = std::max(max_layer, p.layer);
        EXPECT_EQ(max_layer, expected - 1);
    }
    // The whole stalk (cut_to defaults to infinity): 0.384 m -> floor(0.380 / 0.004) + 1 = 96.
    EXPECT_EQ(buildStalk(taperedSpec()).layers.size(), 96u);
}

TEST(StalkBuilder, InternodeAndInterpolatedDiameters)
{
    const StalkSpec spec = taperedSpec();
    // Hand-computed: before the first mid-length (0.048) the first internode's values.
    auto d = stalkdem::stalkDiameters(spec, 0.01);
    EXPECT_NEAR(d.first, 0.026, 1e-12);
    EXPECT_NEAR(d.second, 0.021, 1e-12);
    // s = 0.076: f = (0.076 - 0.048) / 0.112 = 0.25 -> 0.026 - 0.25 * 0.004 = 0.025,
    // 0.021 - 0.25 * 0.003 = 0.02025.
    d = stalkdem::stalkDiameters(spec, 0.076);
    EXPECT_NEAR(d.first, 0.025, 1e-12);
    EXPECT_NEAR(d.second, 0.02025, 1e-12);
    // s = 0.268: f = (0.268 - 0.160) / 0.144 = 0.75 -> 0.022 - 0.75 * 0.003 = 0.01975,
    // 0.018 - 0.75 * 0.002 = 0.0165.
    d = stalkdem::stalkDiameters(spec, 0.268);
    EXPECT_NEAR(d.first, 0.01975, 1e-12);
    EXPECT_NEAR(d.second, 0.0165, 1e-12);
    // Past the last mid-length (0.304): the last internode's values.
    d = stalkdem::stalkDiameters(spec, 0.38);
    EXPECT_NEAR(d.first, 0.019, 1e-12);
    EXPECT_NEAR(d.second, 0.016, 1e-12);

    EXPECT_EQ(stalkdem::stalkInternode(spec, 0.0), 1);
    EXPECT_EQ(stalkdem::stalkInternode(spec, 0.0959), 1);
    EXPECT_EQ(stalkdem::stalkInternode(spec, 0.0961), 2);
    EXPECT_EQ(stalkdem::stalkInternode(spec, 0.2239), 2);
    EXPECT_EQ(stalkdem::stalkInternode(spec, 0.2241), 3);
    EXPECT_EQ(stalkdem::stalkInternode(spec, 0.5), 3); // past the tip: the last one

    // Every layer and particle carries the internode and section of its own s.
    const StalkBuild sb = buildStalk(spec);
    for (const auto& l : sb.layers)
    {
        EXPECT_EQ(l.internode, referenceInternode(l.s)) << "s = " << l.s;
        const auto [dl, ds] = referenceDiameters(l.s);
        EXPECT_NEAR(l.long_diameter, dl, 1e-12);
        EXPECT_NEAR(l.short_diameter, ds, 1e-12);
    }
    for (const auto& p : sb.particles)
        EXPECT_EQ(p.internode, referenceInternode(p.local.z() + spec.cut_from));
}

TEST(StalkBuilder, SkinPulpAndLowerUpperClassification)
{
    StalkSpec spec = taperedSpec();
    for (double thickness : {0.0, 1.2e-3, 5e-3})
    {
        spec.skin_thickness = {thickness};
        const StalkBuild sb = buildStalk(spec);
        // Ring 0 is always skin; ring 1 too when its depth (1 * 4 mm) is inside the skin
        // thickness; ring 2 (8 mm) never here.
        const int skin_rings = thickness > 4e-3 ? 2 : 1;
        std::map<int, int> skin_of_layer, pulp_of_layer, ring1_of_layer;
        for (const auto& p : sb.particles)
        {
            const bool skin = p.ring >= 0 && p.ring < skin_rings;
            const int expected_skin =
                referenceInternode(p.local.z()) >= 3 ? kUpperSkin : kLowerSkin;
            EXPECT_EQ(p.material, skin ? expected_skin : kPulp)
                << "thickness " << thickness << " layer " << p.layer << " ring " << p.ring;
            (skin ? skin_of_layer : pulp_of_layer)[p.layer] += 1;
            ring1_of_layer[p.layer] += p.ring == 1;
        }
        for (std::size_t k = 0; k < sb.layers.size(); ++k)
        {
            const int layer = static_cast<int>(k);
            EXPECT_EQ(sb.layers[k].skin, skin_of_layer[layer]);
            EXPECT_EQ(sb.layers[k].pulp, pulp_of_layer[layer]);
            if (thickness < 4e-3)
                EXPECT_GT(sb.layers[k].pulp, 0) << "the 16 mm section should still hold pulp";
            else
                EXPECT_GT(ring1_of_layer[layer], 0) << "a second skin ring was expected";
        }
        // Both skins are used: internodes 1-2 lower, 3 upper.
        const auto count = [&](int m)
        {
            return std::count_if(sb.particles.begin(), sb.particles.end(),
                                 [&](const StalkParticle& p) { return p.material == m; });
        };
        EXPECT_GT(count(kLowerSkin), 0);
        EXPECT_GT(count(kUpperSkin), 0);
    }
}

TEST(StalkBuilder, SkinThicknessPerInternode)
{
    // A 5 mm skin in internode 2 only: its layers get a second skin ring (ring 1 lies 4 mm
    // deep), internodes 1 and 3 keep one.
    StalkSpec spec = taperedSpec();
    spec.skin_thickness = {1e-3, 5e-3, 1e-3};
    const StalkBuild sb = buildStalk(spec);
    int ring1_skin[4] = {0, 0, 0, 0}, ring1_pulp[4] = {0, 0, 0, 0};
    for (const auto& p : sb.particles)
        if (p.ring == 1)
            (p.material == kPulp ? ring1_pulp : ring1_skin)[p.internode] += 1;
    EXPECT_EQ(ring1_skin[1], 0);
    EXPECT_GT(ring1_pulp[1], 0);
    EXPECT_GT(ring1_skin[2], 0);
    EXPECT_EQ(ring1_pulp[2], 0);
    EXPECT_EQ(ring1_skin[3], 0);
    EXPECT_GT(ring1_pulp[3], 0);
}

TEST(StalkBuilder, MassesFromRindAndPithDensities)
{
    StalkSpec spec = taperedSpec();
    spec.cut_from = 0.046; // layers at s = 0.048 + k * 0.004: every mid-length is a layer
    // One rind thickness per internode, thinning toward the tip as a real rind does.
    spec.skin_thickness = {1.6e-3, 1.2e-3, 0.85e-3};
    spec.rind_density = 1100;
    spec.pith_density = 250;
    const double d = spec.spacing;
    const StalkBuild sb = buildStalk(spec);
    const double mids[3] = {0.048, 0.160, 0.304};
    for (int in = 1; in <= 3; ++in)
    {
        const double t = spec.skin_thickness[static_cast<std::size_t>(in - 1)];
        const int layer = static_cast<int>(std::lround((mids[in - 1] - 0.048) / d));
        ASSERT_NEAR(sb.layers[layer].s, mids[in - 1], 1e-12);
        const auto [dl, ds] = referenceDiameters(mids[in - 1]);
        const double a = 0.5 * dl, b = 0.5 * ds;
        // Real rind: the elliptical ring between (a, b) and (a - t, b - t), one layer long.
        const double rind = spec.rind_density * kPi * (a * b - (a - t) * (b - t)) * d;
        const double pith = spec.pith_density * kPi * (a - t) * (b - t) * d;
        double skin_mass = 0, pulp_mass = 0;
        for (const auto& p : layerOf(sb, layer))
            (p.material == kPulp ? pulp_mass : skin_mass) += p.mass;
        EXPECT_NEAR(skin_mass, rind, 1e-9 * rind) << "internode " << in;
        EXPECT_NEAR(pulp_mass, pith, 1e-9 * pith) << "internode " << in;
    }
    // One mass per internode and material, and every particle has one.
    std::map<std::pair<int, int>, double> mass_of;
    for (const auto& p : sb.particles)
    {
        ASSERT_GT(p.mass, 0);
        const auto key = std::make_pair(p.internode, p.material);
        if (!mass_of.count(key))
            mass_of[key] = p.mass;
        EXPECT_EQ(p.mass, mass_of[key]);
    }
    // Without densities the masses are left to the material (0 here).
    const StalkBuild plain = buildStalk(taperedSpec());
    for (const auto& p : plain.particles)
        ASSERT_EQ(p.mass, 0.0);
}

TEST(StalkBuilder, CoreLineAlongTheLongAxis)
{
    // 24 x 13 mm section, r = 2, d = 4: ring 0 (10, 4.5) mm; ring 1 (6, 0.5) is too narrow,
    // so the core is a line on the long axis with |x| <= 6 mm.
    StalkSpec spec = taperedSpec();
    spec.internode_lengths = {0.05};
    spec.long_diameter = {0.024};
    spec.short_diameter = {0.013};
    const StalkBuild sb = buildStalk(spec);
    int line = 0;
    for (const auto& p : sb.particles)
    {
        EXPECT_TRUE(p.ring == 0 || p.ring == -1) << p.ring;
        if (p.ring == -1)
        {
            ++line;
            EXPECT_NEAR(p.local.y(), 0.0, 1e-15);
            EXPECT_LE(std::abs(p.local.x()), 6e-3 * (1 + 1e-12));
            EXPECT_EQ(p.material, kPulp);
        }
    }
    EXPECT_GT(line, 0);
    expectNoCloserThanSpacing(spec, sb);
}

TEST(StalkBuilder, CentreParticleWhereAnEvenCoreLineDoesNotFit)
{
    // The paper's lower compression specimen at internode 2, 24.17 x 20.39 mm, r = 2, d = 4:
    // ring 1 has semi-axes (6.085, 4.195) mm, so the core line would be the two points
    // x = +-2.085 mm, y = 0, each closer than 4 mm to ring 1 (it passes (3.5, 3.4) mm there).
    // The centre is 4.195 mm or more from every ring-1 point, so a particle fits there, and
    // every layer must have it: one pulp particle at the section's centre, the only core one.
    StalkSpec spec = taperedSpec();
    spec.internode_lengths = {0.04};
    spec.long_diameter = {0.02417};
    spec.short_diameter = {0.02039};
    const StalkBuild sb = buildStalk(spec);
    std::map<int, int> centre, core;
    for (const auto& p : sb.particles)
    {
        if (p.ring != -1)
            continue;
        ++core[p.layer];
        if (std::hypot(p.local.x(), p.local.y()) < 1e-12)
        {
            ++centre[p.layer];
            EXPECT_EQ(p.material, kPulp);
        }
    }
    ASSERT_FALSE(sb.layers.empty());
    for (std::size_t l = 0; l < sb.layers.size(); ++l)
    {
        EXPECT_EQ(centre[static_cast<int>(l)], 1) << "layer " << l;
        EXPECT_EQ(core[static_cast<int>(l)], 1) << "layer " << l;
    }
    expectNoCloserThanSpacing(spec, sb);
}

/// The std::invalid_argument message of building `spec` ("" and a test failure otherwise).
std::string errorOf(const StalkSpec& spec)
{
    try
    {
        (void)buildStalk(spec);
    }
    catch (const std::invalid_argument& e)
    {
        return e.what();
    }
    ADD_FAILURE() << "the spec was accepted";
    return "";
}

/// One internode of constant section (long x short diameter) at r = 1 mm, spacing 2 mm,
/// 30 layers, in the hex_core packing.
StalkSpec hexPrism(double long_d, double short_d, double skin = 1e-3)
{
    StalkSpec s;
    s.particle_radius = 1e-3;
    s.spacing = 2e-3;
    s.internode_lengths = {0.06};
    s.long_diameter = {long_d};
    s.short_diameter = {short_d};
    s.skin_thickness = {skin};
    s.lower_skin = kLowerSkin;
    s.upper_skin = kUpperSkin;
    s.pulp = kPulp;
    s.packing = StalkPacking::kHexCore;
    return s;
}

/// Mean pulp particles per layer over the first three layers (one offset cycle).
double meanPulpOfThreeLayers(const StalkBuild& sb)
{
    int n = 0;
    for (const auto& p : sb.particles)
        n += p.layer < 3 && p.material == kPulp;
    return n / 3.0;
}

TEST(StalkBuilder, HexCoreGeometry)
{
    // Every centre inside the section, none closer than the spacing, on a small and an
    // elongated section.
    for (const auto& [dl, ds] : {std::pair{0.0118, 0.0100}, std::pair{0.0232, 0.0150}})
    {
        StalkSpec spec = hexPrism(dl, ds);
        spec.internode_lengths = {0.012};
        const StalkBuild sb = buildStalk(spec);
        expectNoCloserThanSpacing(spec, sb);
        for (const auto& p : sb.particles)
            EXPECT_LE(std::pow(p.local.x() / (0.5 * dl - 1e-3), 2) +
                          std::pow(p.local.y() / (0.5 * ds - 1e-3), 2),
                      1 + 1e-9);
    }
}

TEST(StalkBuilder, HexCoreLatticeDensityInALargeSection)
{
    // A 100 mm round section: the pulp inside the skin ring fills a disk of radius about
    // R - r - d at the triangular lattice's 2 / (sqrt(3) d^2) per area. The boundary of a
    // disk 23 spacings across moves the count by well under 10 %.
    const StalkBuild sb = buildStalk(hexPrism(0.1, 0.1));
    const double d = 2e-3, rin = 0.05 - 1e-3 - d;
    const double expected = kPi * rin * rin * 2.0 / (std::sqrt(3.0) * d * d);
    EXPECT_NEAR(meanPulpOfThreeLayers(sb) / expected, 1.0, 0.05)
        << meanPulpOfThreeLayers(sb) << " pulp particles per layer, lattice density gives "
        << expected;
}

TEST(StalkBuilder, HexCorePulpCountFollowsTheArea)
{
    // The upper internode 8 specimen (11.8 x 10.0 mm) at R = 1 mm grown in 1 % steps to
    // x 1.5. The rings packing's core jumps up and down (6, 8, 5, 8, 12, 9, 13, 18, 13 ...
    // pulp per layer; it falls by 3 to 5 particles four times and strays 3.8 from its
    // least-squares line in the area). The lattice's count over its three offsets must never
    // fall by more than one particle from one step to the next (it falls by 0.67 at most) and
    // stay within 2.5 particles of its own line (2.0 at most).
    std::vector<double> area, pulp;
    for (int k = 0; k <= 50; ++k)
    {
        const double f = 1.0 + 0.01 * k;
        const double dl = 0.0118 * f, ds = 0.0100 * f;
        area.push_back(kPi / 4 * dl * ds);
        pulp.push_back(meanPulpOfThreeLayers(buildStalk(hexPrism(dl, ds))));
    }
    const auto n = static_cast<double>(area.size());
    double sa = 0, sp = 0, saa = 0, sap = 0;
    for (std::size_t k = 0; k < area.size(); ++k)
    {
        sa += area[k];
        sp += pulp[k];
        saa += area[k] * area[k];
        sap += area[k] * pulp[k];
    }
    const double slope = (n * sap - sa * sp) / (n * saa - sa * sa);
    const double icept = (sp - slope * sa) / n;
    EXPECT_GT(slope, 0);
    for (std::size_t k = 0; k < area.size(); ++k)
    {
        SCOPED_TRACE("scale " + std::to_string(1.0 + 0.01 * static_cast<double>(k)));
        EXPECT_NEAR(pulp[k], icept + slope * area[k], 2.5);
        if (k > 0)
        {
            EXPECT_GE(pulp[k], pulp[k - 1] - 1.0);
        }
    }
}

TEST(StalkBuilder, HexCoreOffsetsRepeatEveryThirdLayer)
{
    const StalkBuild sb = buildStalk(hexPrism(0.0152, 0.0129));
    auto pulpOf = [&](int layer)
    {
        std::vector<std::pair<double, double>> xy;
        for (const auto& p : layerOf(sb, layer))
            if (p.material == kPulp)
                xy.emplace_back(p.local.x(), p.local.y());
        std::sort(xy.begin(), xy.end());
        return xy;
    };
    EXPECT_NE(pulpOf(0), pulpOf(1));
    EXPECT_NE(pulpOf(1), pulpOf(2));
    EXPECT_NE(pulpOf(0), pulpOf(2));
    EXPECT_EQ(pulpOf(0), pulpOf(3));
    EXPECT_EQ(pulpOf(2), pulpOf(5));
    // the skin ring is the rings packing's ring 0 in every layer
    for (const auto& p : sb.particles)
        EXPECT_EQ(p.material == kLowerSkin, p.ring == 0);
}

TEST(StalkBuilder, HexCoreSkinRingsWithinTheThickness)
{
    // A 4.5 mm rind at a 2 mm spacing: rings 0, 1 and 2 start within it (0, 2, 4 mm) and are
    // skin; the lattice inside them is pulp.
    const StalkBuild sb = buildStalk(hexPrism(0.03, 0.026, 4.5e-3));
    std::map<int, std::pair<int, int>> by_ring; // ring -> (skin, pulp)
    for (const auto& p : sb.particles)
        (p.material == kLowerSkin ? by_ring[p.ring].first : by_ring[p.ring].second) += 1;
    ASSERT_EQ(by_ring.size(), 4u);
    for (int ring : {0, 1, 2})
        EXPECT_EQ(by_ring[ring].second, 0) << "ring " << ring;
    EXPECT_EQ(by_ring[3].first, 0);
    EXPECT_GT(by_ring[3].second, 0);
}

TEST(StalkBuilder, InvalidInputThrows)
{
    StalkSpec s = taperedSpec();
    s.short_diameter.pop_back();
    EXPECT_NE(errorOf(s).find("short_diameters"), std::string::npos);

    s = taperedSpec();
    s.long_diameter.push_back(0.02);
    EXPECT_NE(errorOf(s).find("long_diameters"), std::string::npos);

    s = taperedSpec();
    s.long_diameter[1] = 0.017; // < short 0.018
    EXPECT_NE(errorOf(s).find("internode 2"), std::string::npos);

    s = taperedSpec();
    s.spacing = 3.9e-3; // < 2 r
    EXPECT_NE(errorOf(s).find("spacing"), std::string::npos);

    s = taperedSpec();
    s.internode_lengths.clear();
    s.long_diameter.clear();
    s.short_diameter.clear();
    EXPECT_NE(errorOf(s).find("internode_lengths"), std::string::npos);

    s = taperedSpec();
    s.cut_from = 0.40; // the stalk is 0.384 m long
    s.cut_to = 0.45;
    EXPECT_NE(errorOf(s).find("cut"), std::string::npos);

    s = taperedSpec();
    s.cut_from = 0.382; // 2 mm left: less than one particle diameter
    EXPECT_NE(errorOf(s).find("cut"), std::string::npos);

    s = taperedSpec();
    s.cut_from = -0.01;
    EXPECT_NE(errorOf(s).find("cut"), std::string::npos);

    s = taperedSpec();
    s.cut_from = 0.2;
    s.cut_to = 0.1;
    EXPECT_NE(errorOf(s).find("cut"), std::string::npos);

    s = taperedSpec();
    s.short_diameter = {0.021, 0.0035, 0.016}; // b - r < 0 in internode 2
    s.long_diameter = {0.026, 0.0036, 0.019};
    EXPECT_NE(errorOf(s).find("narrower than one particle"), std::string::npos);

    s = taperedSpec();
    s.pulp = kLowerSkin;
    EXPECT_NE(errorOf(s).find("pulp"), std::string::npos);

    s = taperedSpec();
    s.rind_density = 1000; // pith missing
    s.skin_thickness = {1e-3};
    EXPECT_NE(errorOf(s).find("pith_density"), std::string::npos);

    s = taperedSpec();
    s.skin_thickness = {1e-3, 1e-3}; // three internodes
    EXPECT_NE(errorOf(s).find("skin_thickness: expected one thickness or 3"), std::string::npos);

    s = taperedSpec();
    s.skin_thickness = {1e-3, -1e-3, 1e-3};
    EXPECT_NE(errorOf(s).find("skin_thickness[1]"), std::string::npos);

    s = taperedSpec();
    s.skin_thickness = {1e-3, 0.0, 1e-3};
    s.rind_density = 1000;
    s.pith_density = 200;
    EXPECT_NE(errorOf(s).find("in every internode"), std::string::npos);

    // Control: the unmodified spec builds.
    EXPECT_NO_THROW((void)buildStalk(taperedSpec()));
}

} // namespace
