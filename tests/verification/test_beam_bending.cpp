/// \file
/// Three-point bending of bonded lattice beams of 2 mm spheres (4.4 mm apart, so the Hertz
/// contacts never act; nearest-neighbour bonds only). Simply supported: the end particles
/// (for a 3D section, the end particles on the neutral axis) have their translation clamped
/// and rotation free; a point load F acts at mid-span (on the central particle, or spread over
/// the central cross-section). Potyondy & Cundall (2004) local damping (alpha = 0.7) relaxes
/// the beam to its static state, and the stiffness is k = F / deflection.
///
/// Expected values:
///  * Timoshenko beam, simply supported, central load (e.g. Timoshenko & Gere, Mechanics of
///    Materials): deflection = F S^3 / (48 EI) + F S / (4 kappa GA).
///    A bond of length L_b is a beam segment with bending stiffness M = S_n I theta, so
///    EI = S_n I L_b per bonded row, plus the axial springs S_n A of the rows at distance z
///    from the neutral axis: EI = sum_rows S_n A L_b z^2 + n_rows S_n I L_b.
///    A chain's shear deformation sits in the bonds' shear springs directly (relative
///    transverse displacement of the contact point, V = S_t A gamma L_b), so GA = S_t A L_b
///    and kappa = 1: there is no shear-stress profile over a section to average.
///  * The discrete chain exactly (Castigliano over the bonds' springs, moments taken at the
///    bonds' contact points x_k = (k + 1/2) L_b):
///    deflection = F S^3 / (48 EI) (1 - L_b^2 / S^2) + F S / (4 GA).
///  * For any lattice, an independent small-displacement stiffness matrix of the same bond
///    springs (assembled and solved here with Eigen): the time-stepped relaxation must reach it.
/// Mass does not enter a static stiffness; density (1000 kg/m^3, assumed) only sets the
/// time scale, and the number of steps to relax is density independent (critical step and
/// slowest period both scale with sqrt(m)), so no mass scaling is needed.
/// Bond values: the paper's lower skin (S_n = 5.5e9, S_t = 5.5e8 N/m^3), R_B varied.

#include "deck/deck.hpp"
#include "sim/simulation.hpp"
#include "support/skin_bond_deck.hpp"

#include <Eigen/Sparse>
#include <fmt/format.h>
#include <fmt/ranges.h>
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <numbers>
#include <string>
#include <vector>

namespace
{

using stalkdem::Simulation;
using stalkdem::Vec3;

constexpr double kPi = std::numbers::pi;
constexpr double kSn = 5.5e9;       // N/m^3 (paper Table 1)
constexpr double kSt = 5.5e8;       // N/m^3 (paper Table 1)
constexpr double kSpacing = 4.4e-3; // m, L_b
constexpr double kRadius = 2.0e-3;  // m

struct Beam
{
    int bonds = 14;     ///< along the span (even: the load sits on a particle)
    int ny = 1, nz = 1; ///< particles across the section
    double disk_radius = 1.1e-3;
    double span() const { return bonds * kSpacing; }
    int nx() const { return bonds + 1; }
    /// Deck id of lattice particle (i, j, k); [[lattice]] numbers x fastest, from 1.
    int id(int i, int j, int k) const { return 1 + i + nx() * (j + ny * k); }
};

struct Section
{
    double area, inertia, polar; ///< A, I = pi R^4 / 4, J = 2 I
};

Section section(double rb)
{
    return {kPi * rb * rb, 0.25 * kPi * std::pow(rb, 4), 0.5 * kPi * std::pow(rb, 4)};
}

/// EI = sum over rows of S_n A L_b z^2 + n_rows S_n I L_b; z from the section's centre.
double bendingStiffness(const Beam& b)
{
    const Section s = section(b.disk_radius);
    double sum_z2 = 0;
    for (int k = 0; k < b.nz; ++k)
    {
        const double z = (k - 0.5 * (b.nz - 1)) * kSpacing;
        sum_z2 += b.ny * z * z;
    }
    return kSn * s.area * kSpacing * sum_z2 + b.ny * b.nz * kSn * s.inertia * kSpacing;
}

/// GA with kappa = 1: every row's shear springs in parallel.
double shearStiffness(const Beam& b)
{
    return b.ny * b.nz * kSt * section(b.disk_radius).area * kSpacing;
}

double timoshenkoCompliance(const Beam& b, double kappa = 1.0)
{
    const double s = b.span();
    return s * s * s / (48.0 * bendingStiffness(b)) + s / (4.0 * kappa * shearStiffness(b));
}

double discreteChainCompliance(const Beam& b)
{
    const double s = b.span();
    return s * s * s / (48.0 * bendingStiffness(b)) * (1.0 - kSpacing * kSpacing / (s * s)) +
           s / (4.0 * shearStiffness(b));
}

std::vector<int> supportIds(const Beam& b)
{
    std::vector<int> ids;
    const int k = (b.nz - 1) / 2; // the neutral-axis layer (nz odd) or the bottom of two
    for (int i : {0, b.bonds})
        for (int j = 0; j < b.ny; ++j)
            ids.push_back(b.id(i, j, k));
    return ids;
}

std::vector<int> loadIds(const Beam& b)
{
    std::vector<int> ids;
    for (int k = 0; k < b.nz; ++k)
        for (int j = 0; j < b.ny; ++j)
            ids.push_back(b.id(b.bonds / 2, j, k));
    return ids;
}

std::string idList(const std::vector<int>& ids)
{
    return fmt::format("[{}]", fmt::join(ids, ", "));
}

std::string beamDeck(const Beam& b, double load)
{
    const auto loaded = loadIds(b);
    return fmt::format(
        R"(
[simulation]
dt = 1e-9
steps = 1
local_damping = 0.7

{tables}
[[lattice]]
material = "skin"
radius = {r:.17g}
origin = [0, 0, 0]
counts = [{nx}, {ny}, {nz}]
spacing = {l:.17g}

[[motion]]
ids = {supports}
fix = ["translation"]

[[motion]]
ids = {loaded}
force = [0, 0, {f:.17g}]
)",
        fmt::arg("tables", stalkdem::test::skinBondTables({.normal_stiffness = kSn,
                                                           .shear_stiffness = kSt,
                                                           .disk_radius = b.disk_radius})),
        fmt::arg("r", kRadius), fmt::arg("nx", b.nx()), fmt::arg("ny", b.ny), fmt::arg("nz", b.nz),
        fmt::arg("l", kSpacing), fmt::arg("supports", idList(supportIds(b))),
        fmt::arg("loaded", idList(loaded)), fmt::arg("f", -load / double(loaded.size())));
}

/// Small-displacement stiffness of the same bond springs, assembled independently of the
/// kernel: for a bond a -> b with unit normal n and arms la, lb, the contact-point
/// displacement is D = u_b - u_a + lb n x th_b + la n x th_a and the relative rotation
/// R = th_b - th_a; the energy is 1/2 D.(S_n A nn + S_t A (1 - nn)) D +
/// 1/2 R.(S_t J nn + S_n I (1 - nn)) R. Clamped translations are removed. Returns the mean
/// z displacement of the loaded particles per unit total load (m/N).
double matrixCompliance(const Beam& b, const Simulation& sim)
{
    const auto& p = sim.particles();
    const auto& bonds = sim.bonds();
    const std::size_t n = p.n_owned, ndof = 6 * n;
    const Section s = section(b.disk_radius);
    std::vector<Eigen::Triplet<double>> trip;
    auto cross = [](const Vec3& v)
    {
        Eigen::Matrix3d m;
        m << 0, -v.z(), v.y(), v.z(), 0, -v.x(), -v.y(), v.x(), 0;
        return m;
    };
    for (std::size_t k = 0; k < bonds.size(); ++k)
    {
        const std::size_t ia = bonds.a[k], ib = bonds.b[k];
        const Vec3 d = p.position[ib] - p.position[ia];
        const Vec3 nrm = d.normalized();
        const double la = d.norm() * p.radius[ia] / (p.radius[ia] + p.radius[ib]);
        const double lb = d.norm() - la;
        const Eigen::Matrix3d nn = nrm * nrm.transpose(), id = Eigen::Matrix3d::Identity();
        const Eigen::Matrix3d du = kSn * s.area * nn + kSt * s.area * (id - nn);
        const Eigen::Matrix3d dr = kSt * s.polar * nn + kSn * s.inertia * (id - nn);
        Eigen::Matrix<double, 3, 12> bu = Eigen::Matrix<double, 3, 12>::Zero();
        Eigen::Matrix<double, 3, 12> br = Eigen::Matrix<double, 3, 12>::Zero();
        bu.block<3, 3>(0, 0) = -id;
        bu.block<3, 3>(0, 3) = la * cross(nrm);
        bu.block<3, 3>(0, 6) = id;
        bu.block<3, 3>(0, 9) = lb * cross(nrm);
        br.block<3, 3>(0, 3) = -id;
        br.block<3, 3>(0, 9) = id;
        const Eigen::Matrix<double, 12, 12> ke =
            bu.transpose() * du * bu + br.transpose() * dr * br;
        const std::size_t base[2] = {6 * ia, 6 * ib};
        for (int r = 0; r < 12; ++r)
            for (int c = 0; c < 12; ++c)
                trip.emplace_back(base[r / 6] + r % 6, base[c / 6] + c % 6, ke(r, c));
    }
    // Rigid spin of a straight chain about its own axis costs no energy and is not loaded;
    // pin it with a soft spring on one particle (it decouples from the bending DOFs).
    trip.emplace_back(6 * (n / 2) + 3, 6 * (n / 2) + 3, 1e-6);
    // Clamp: keep the DOFs that are free.
    std::vector<long> map(ndof, -1);
    long nfree = 0;
    for (std::size_t i = 0; i < n; ++i)
        for (int c = 0; c < 6; ++c)
            if (!(c < 3 && (p.motion[i] & stalkdem::kPrescribedTranslation)))
                map[6 * i + c] = nfree++;
    std::vector<Eigen::Triplet<double>> kept;
    for (const auto& t : trip)
        if (map[t.row()] >= 0 && map[t.col()] >= 0)
            kept.emplace_back(map[t.row()], map[t.col()], t.value());
    Eigen::SparseMatrix<double> kmat(nfree, nfree);
    kmat.setFromTriplets(kept.begin(), kept.end());
    Eigen::VectorXd f = Eigen::VectorXd::Zero(nfree);
    const auto loaded = loadIds(b);
    for (int id : loaded)
        f[map[6 * *sim.localIndex(id) + 2]] = -1.0 / double(loaded.size());
    Eigen::SimplicialLDLT<Eigen::SparseMatrix<double>> solver(kmat);
    EXPECT_EQ(solver.info(), Eigen::Success);
    const Eigen::VectorXd u = solver.solve(f);
    double w = 0;
    for (int id : loaded)
        w += u[map[6 * *sim.localIndex(id) + 2]];
    return -w / double(loaded.size());
}

struct Measured
{
    double compliance_sim;    ///< m/N, time-stepped static state
    double compliance_matrix; ///< m/N, independent linear solve
    long steps;
};

/// Relaxes the loaded beam. The load is sized from the Timoshenko estimate so that the
/// deflection is 2e-5 of the span: geometric (membrane) stiffening ~ (deflection/span)^2
/// A/I S^2 stays below 1e-4.
Measured relax(const Beam& b)
{
    const double load = 2e-5 * b.span() / timoshenkoCompliance(b);
    const std::string text = beamDeck(b, load);
    double dt = 0, compliance_matrix = 0;
    {
        // Undeformed beam: bonds form at construction; its critical step and linear solve.
        const Simulation probe(stalkdem::deck::parseDeck(text, "beam").setup);
        dt = 0.5 * probe.timeStepReport().critical();
        compliance_matrix = matrixCompliance(b, probe);
    }
    Simulation sim(
        stalkdem::deck::parseDeck(text, "beam", {fmt::format("simulation.dt={:.17g}", dt)}).setup);
    const auto loaded = loadIds(b);
    std::vector<std::size_t> idx;
    std::vector<double> z0;
    for (int id : loaded)
    {
        idx.push_back(*sim.localIndex(id));
        z0.push_back(sim.particles().position[idx.back()].z());
    }
    auto deflection = [&]
    {
        double w = 0;
        for (std::size_t q = 0; q < idx.size(); ++q)
            w += z0[q] - sim.particles().position[idx[q]].z();
        return w / double(idx.size());
    };
    // Converged when the deflection changes by less than 1e-7 of itself over a chunk, three
    // chunks in a row.
    const int chunk = 2000;
    const long max_steps = 2000000;
    double prev = 0;
    int calm = 0;
    long steps = 0;
    while (steps < max_steps && calm < 3)
    {
        for (int s = 0; s < chunk; ++s)
            sim.step();
        steps += chunk;
        const double w = deflection();
        calm = std::abs(w - prev) < 1e-7 * std::abs(w) ? calm + 1 : 0;
        prev = w;
    }
    EXPECT_EQ(calm, 3) << "did not relax in " << max_steps << " steps";
    EXPECT_EQ(sim.activeContacts(), 0u);
    EXPECT_EQ(sim.bonds().intact(), sim.bonds().size());
    return {deflection() / load, compliance_matrix, steps};
}

/// 0.5 %: the relaxation is stopped at 1e-7 per chunk, membrane stiffening is < 1e-4 and the
/// rotated-frame update differs from the linear model by O(rotation) ~ 1e-4.
constexpr double kMatrixTol = 5e-3;
/// 5 %: beam theory (the brief's requirement); for the chain it is met to ~0.5 %.
constexpr double kTheoryTol = 5e-2;

TEST(BeamBending, ChainStiffnessVsSpanAndDiskRadius)
{
    struct Row
    {
        Beam beam;
        Measured m;
    };
    std::vector<Row> rows;
    for (int bonds : {14, 20, 30})
        rows.push_back({Beam{bonds, 1, 1, 1.1e-3}, {}});
    for (double rb : {0.8e-3, 1.4e-3})
        rows.push_back({Beam{20, 1, 1, rb}, {}});
    for (auto& r : rows)
        r.m = relax(r.beam);

    std::printf("chain (1 x 1 section), L_b = 4.4 mm, S_n = 5.5e9, S_t = 5.5e8 N/m^3\n");
    std::printf("%6s %6s %9s %12s %12s %12s %12s %9s %9s\n", "bonds", "R_B", "steps", "k_sim",
                "k_matrix", "k_discrete", "k_timosh", "sim/disc", "sim/tim");
    for (const auto& r : rows)
    {
        const double k_sim = 1.0 / r.m.compliance_sim, k_mat = 1.0 / r.m.compliance_matrix;
        const double k_disc = 1.0 / discreteChainCompliance(r.beam);
        const double k_tim = 1.0 / timoshenkoCompliance(r.beam);
        std::printf("%6d %6.2f %9ld %12.6e %12.6e %12.6e %12.6e %9.5f %9.5f\n", r.beam.bonds,
                    r.beam.disk_radius * 1e3, r.m.steps, k_sim, k_mat, k_disc, k_tim,
                    k_sim / k_disc, k_sim / k_tim);
        EXPECT_NEAR(k_sim / k_mat, 1.0, kMatrixTol) << r.beam.bonds << " bonds";
        // The matrix and the closed-form discrete chain are the same linear model: 1e-9.
        EXPECT_NEAR(k_mat / k_disc, 1.0, 1e-9) << r.beam.bonds << " bonds";
        EXPECT_NEAR(k_sim / k_disc, 1.0, kMatrixTol) << r.beam.bonds << " bonds";
        EXPECT_NEAR(k_sim / k_tim, 1.0, kTheoryTol) << r.beam.bonds << " bonds";
    }
    // Scalings relative to the 20-bond, R_B = 1.1 mm chain (rows[1]).
    const double k_ref = 1.0 / rows[1].m.compliance_sim;
    const double c_ref = timoshenkoCompliance(rows[1].beam);
    for (const auto& r : rows)
    {
        const double ratio = (1.0 / r.m.compliance_sim) / k_ref;
        const double theory = c_ref / timoshenkoCompliance(r.beam);
        const double bending_only = std::pow(r.beam.span() / rows[1].beam.span(), -3.0) *
                                    std::pow(r.beam.disk_radius / rows[1].beam.disk_radius, 4.0);
        std::printf("  scaling %2d bonds R_B %.2f mm: k/k_ref = %.5f, Timoshenko %.5f, "
                    "S^-3 R_B^4 %.5f\n",
                    r.beam.bonds, r.beam.disk_radius * 1e3, ratio, theory, bending_only);
        EXPECT_NEAR(ratio / theory, 1.0, kTheoryTol);
    }
}

TEST(BeamBending, ThreeByThreeSectionStiffnessVsSpan)
{
    std::vector<Beam> beams{{14, 3, 3, 1.1e-3}, {20, 3, 3, 1.1e-3}, {30, 3, 3, 1.1e-3}};
    std::vector<Measured> ms;
    for (const auto& b : beams)
        ms.push_back(relax(b));
    // Fit deflection / F = S^3 / (48 EI) + S / (4 GA) to the three spans (least squares in
    // 1/EI, 1/GA), then compare EI with the section sum and report kappa = GA / (9 S_t A L_b).
    Eigen::Matrix<double, 3, 2> a;
    Eigen::Vector3d y;
    for (int q = 0; q < 3; ++q)
    {
        const double s = beams[q].span();
        a(q, 0) = s * s * s / 48.0;
        a(q, 1) = s / 4.0;
        y(q) = ms[q].compliance_sim;
    }
    const Eigen::Vector2d x = a.colPivHouseholderQr().solve(y);
    const double ei_fit = 1.0 / x(0), ga_fit = 1.0 / x(1);
    const double ei = bendingStiffness(beams[0]), ga = shearStiffness(beams[0]);
    std::printf("3 x 3 section: EI = %.6e N m^2 (fit %.6e, ratio %.4f), GA(kappa=1) = %.6e N "
                "(fit %.6e, kappa = %.4f)\n",
                ei, ei_fit, ei_fit / ei, ga, ga_fit, ga_fit / ga);
    std::printf("%6s %9s %12s %12s %12s %12s %9s\n", "bonds", "steps", "k_sim", "k_matrix",
                "k_tim(k=1)", "k_tim(fit)", "sim/mat");
    for (int q = 0; q < 3; ++q)
    {
        const double k_sim = 1.0 / ms[q].compliance_sim;
        const double k_mat = 1.0 / ms[q].compliance_matrix;
        const double k_fit = 1.0 / (a.row(q).dot(x));
        std::printf("%6d %9ld %12.6e %12.6e %12.6e %12.6e %9.5f\n", beams[q].bonds, ms[q].steps,
                    k_sim, k_mat, 1.0 / timoshenkoCompliance(beams[q]), k_fit, k_sim / k_mat);
        EXPECT_NEAR(k_sim / k_mat, 1.0, kMatrixTol) << beams[q].bonds << " bonds";
        // Beam behaviour: one (EI, GA) pair fits all three spans.
        EXPECT_NEAR(k_sim / k_fit, 1.0, 1e-2) << beams[q].bonds << " bonds";
    }
    EXPECT_NEAR(ei_fit / ei, 1.0, kTheoryTol) << "EI = sum S_n A L z^2 + n S_n I L";
    // kappa of a nearest-neighbour lattice is far below 1: the shear passes in series through
    // the x-bonds' shear springs and the interlayer (z-bond) shear springs, which must carry
    // the complementary shear flow q = V Q / I between the rows. A statically admissible
    // shear-flow field (rows' axial forces ~ z, z-bond bending springs idle; per column of
    // three rows: x-bond shears V/4, V/2, V/4 and interlayer shears V/2, V/2) gives the
    // complementary energy 7/8 V^2 / (2 S_t A) per bond length against 1/3 for kappa = 1,
    // i.e. kappa >= 8/21 = 0.381 (minimum complementary energy: a lower bound on stiffness).
    EXPECT_GT(ga_fit / ga, 8.0 / 21.0);
    EXPECT_LT(ga_fit / ga, 1.0);
}

} // namespace
