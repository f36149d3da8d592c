/// \file
/// Direct tests of the parallel-bond kernel physics::ParallelBond::evaluate (Potyondy & Cundall
/// 2004, Int. J. Rock Mech. Min. Sci. 41, 1329; Altair EDEM help, "Bonding" model; EDEM API
/// example CBonded.cpp for the "magnitude" breakage variant). Expected values are computed here
/// from the published formulas:
///   increments  dF_n = S_n A v_n dt, dF_t = S_t A v_t dt, dM_n = S_t J w_n dt, dM_t = S_n I w_t dt
///   stresses    sigma = F_n.n / A + |M_t| R_B / I (signed) or -|F_n| / A + |M_t| R_B / I
///               (magnitude), tau = |F_t| / A + |M_n| R_B / J
///   energy      F_n^2 / (2 S_n A) + F_t^2 / (2 S_t A) + M_n^2 / (2 S_t J) + M_t^2 / (2 S_n I)
///   A = pi R_B^2, J = pi R_B^4 / 2, I = J / 2,
/// and rotations by Rodrigues' formula written out here. Tolerances are relative and stated.

#include "physics/bond/parallel_bond.hpp"

#include <fmt/format.h>
#include <gtest/gtest.h>

#include <cmath>
#include <numbers>

namespace
{

using stalkdem::BondBreakMode;
using stalkdem::Vec3;
using stalkdem::physics::BondInput;
using stalkdem::physics::BondParams;
using stalkdem::physics::BondResult;
using stalkdem::physics::BondState;
using stalkdem::physics::BondSwitches;
using stalkdem::physics::BreakageStress;
using stalkdem::physics::ParallelBond;

constexpr double kPi = std::numbers::pi;
constexpr double kTol = 1e-13; // relative: a handful of double operations per value

/// Paper Table 1 lower skin bond (Zhang et al., corn stalk DEM).
BondParams skinBond()
{
    BondParams p;
    p.normal_stiffness = 5.5e9; // N/m^3
    p.shear_stiffness = 5.5e8;  // N/m^3
    p.sigma_crit = 1.4182e8;    // Pa
    p.tau_crit = 1.243e7;       // Pa
    p.disk_radius = 1.1e-3;     // m
    p.max_distance = 12e-3;     // m, 2 x 6 mm contact radius after bonding (paper)
    return p;
}

const double kRb = 1.1e-3;
const double kA = kPi * kRb * kRb;
const double kJ = 0.5 * kPi * kRb * kRb * kRb * kRb;
const double kI = 0.5 * kJ;
const double kSn = 5.5e9, kSt = 5.5e8;

const Vec3 kN = Vec3(1.0, 2.0, -0.5).normalized();
const Vec3 kT1 = kN.cross(Vec3::UnitZ()).normalized();
const Vec3 kT2 = kN.cross(kT1);

BondInput input(const Vec3& v, const Vec3& w, double dt = 1e-6)
{
    BondInput in;
    in.normal = kN;
    in.distance = 4.0e-3;
    in.arm_a = 1.5e-3; // unequal arms, so a swap shows
    in.arm_b = 2.5e-3;
    in.rel_velocity = v;
    in.rel_omega = w;
    in.mean_spin = Vec3::Zero();
    in.dt = dt;
    return in;
}

BondState stateAlong(const Vec3& n)
{
    BondState s;
    s.normal_ref = n;
    return s;
}

void expectVec(const Vec3& got, const Vec3& want, double scale, const char* what)
{
    EXPECT_LE((got - want).norm(), kTol * scale)
        << what << ": got " << got.transpose() << ", want " << want.transpose();
}

/// Rodrigues: rotation of v by angle about the unit axis k.
Vec3 rodrigues(const Vec3& v, const Vec3& k, double angle)
{
    return v * std::cos(angle) + k.cross(v) * std::sin(angle) +
           k * k.dot(v) * (1.0 - std::cos(angle));
}

TEST(ParallelBondKernel, IncrementsFromRelativeMotion)
{
    const double vn = 0.02, vt = -0.03, wn = 4.0, wt = -7.0, dt = 1e-6;
    const BondSwitches sw; // signed, rotate_with_pair, moments_on_particles
    const BondResult r = ParallelBond::evaluate(
        skinBond(), sw, input(vn * kN + vt * kT1, wn * kN + wt * kT2, dt), stateAlong(kN));
    const Vec3 fn = kSn * kA * vn * dt * kN;
    const Vec3 ft = kSt * kA * vt * dt * kT1;
    const Vec3 mn = kSt * kJ * wn * dt * kN;
    const Vec3 mt = kSn * kI * wt * dt * kT2;
    expectVec(r.state.normal_force, fn, fn.norm(), "normal force");
    expectVec(r.state.shear_force, ft, ft.norm(), "shear force");
    expectVec(r.state.twist_moment, mn, mn.norm(), "twist moment");
    expectVec(r.state.bend_moment, mt, mt.norm(), "bend moment");
    expectVec(r.force_a, fn + ft, (fn + ft).norm(), "force on a");
    // Shear force acting at the contact point: torque arm x n x F_t on each side; the bond
    // moments act +M on a and -M on b.
    const Vec3 ta = 1.5e-3 * kN.cross(ft) + mn + mt;
    const Vec3 tb = 2.5e-3 * kN.cross(ft) - mn - mt;
    expectVec(r.torque_a, ta, ta.norm(), "torque on a");
    expectVec(r.torque_b, tb, tb.norm(), "torque on b");
    expectVec(r.state.normal_ref, kN, 1.0, "normal_ref follows the current normal");
}

TEST(ParallelBondKernel, MomentsOnParticlesSwitchDropsBondMoments)
{
    BondSwitches sw;
    sw.moments_on_particles = false;
    const double dt = 1e-6;
    const BondResult r = ParallelBond::evaluate(
        skinBond(), sw, input(0.01 * kT2, 3.0 * kN - 5.0 * kT1, dt), stateAlong(kN));
    const Vec3 ft = kSt * kA * 0.01 * dt * kT2;
    expectVec(r.torque_a, 1.5e-3 * kN.cross(ft), ft.norm() * 1.5e-3, "torque on a");
    expectVec(r.torque_b, 2.5e-3 * kN.cross(ft), ft.norm() * 2.5e-3, "torque on b");
    // The moments are still stored (they count toward breakage).
    const Vec3 mt = kSn * kI * (-5.0) * dt * kT1;
    expectVec(r.state.bend_moment, mt, mt.norm(), "bend moment stored");
}

TEST(ParallelBondKernel, IncrementsAddToStoredState)
{
    BondState old = stateAlong(kN);
    old.normal_force = 0.3 * kN;
    old.shear_force = 0.02 * kT1 - 0.01 * kT2;
    old.twist_moment = -1e-4 * kN;
    old.bend_moment = 2e-4 * kT2;
    const double dt = 1e-6;
    // rotate_with_pair with an unchanged normal and no spin must leave the old state as is.
    const BondResult r =
        ParallelBond::evaluate(skinBond(), BondSwitches{}, input(0.05 * kN, 2.0 * kT1, dt), old);
    expectVec(r.state.normal_force, old.normal_force + kSn * kA * 0.05 * dt * kN, 0.3, "F_n");
    expectVec(r.state.shear_force, old.shear_force, 0.02, "F_t");
    expectVec(r.state.twist_moment, old.twist_moment, 1e-4, "M_n");
    expectVec(r.state.bend_moment, old.bend_moment + kSn * kI * 2.0 * dt * kT1, 2e-4, "M_t");
}

/// A state with the given stresses' ingredients and no motion: the kernel returns it unchanged
/// (rotate_with_pair off) and evaluates stresses, energy and mode on it.
BondResult evaluateState(double fn, double ft, double mn, double mt, BreakageStress breakage,
                         double distance = 4.0e-3)
{
    BondState s = stateAlong(kN);
    s.normal_force = fn * kN;
    s.shear_force = ft * (0.6 * kT1 + 0.8 * kT2);
    s.twist_moment = mn * kN;
    s.bend_moment = mt * (0.8 * kT1 - 0.6 * kT2);
    BondSwitches sw;
    sw.breakage = breakage;
    sw.rotate_with_pair = false;
    BondInput in = input(Vec3::Zero(), Vec3::Zero());
    in.distance = distance;
    return ParallelBond::evaluate(skinBond(), sw, in, s);
}

TEST(ParallelBondKernel, SignedStresses)
{
    const double fn = 40.0, ft = -3.0, mn = 2e-3, mt = -5e-3; // N, N m
    const BondResult r = evaluateState(fn, ft, mn, mt, BreakageStress::kSigned);
    const double sigma = fn / kA + std::abs(mt) * kRb / kI;
    const double tau = std::abs(ft) / kA + std::abs(mn) * kRb / kJ;
    EXPECT_NEAR(r.sigma_max / sigma, 1.0, kTol);
    EXPECT_NEAR(r.tau_max / tau, 1.0, kTol);
    // Compression subtracts from the bending stress in the signed form.
    const BondResult c = evaluateState(-fn, ft, mn, mt, BreakageStress::kSigned);
    EXPECT_NEAR(c.sigma_max / (-fn / kA + std::abs(mt) * kRb / kI), 1.0, kTol);
}

TEST(ParallelBondKernel, MagnitudeStresses)
{
    const double fn = 40.0, ft = 3.0, mn = -2e-3, mt = 5e-3;
    for (double sign : {1.0, -1.0})
    {
        const BondResult r = evaluateState(sign * fn, ft, mn, mt, BreakageStress::kMagnitude);
        // EDEM API example: sigma = -|F_n| / A + |M_t| R_B / I regardless of the sign of F_n.
        EXPECT_NEAR(r.sigma_max / (-fn / kA + mt * kRb / kI), 1.0, kTol) << "sign " << sign;
        EXPECT_NEAR(r.tau_max / (ft / kA + std::abs(mn) * kRb / kJ), 1.0, kTol);
    }
}

TEST(ParallelBondKernel, ElasticEnergyIsSumOfSpringEnergies)
{
    const double fn = 40.0, ft = 3.0, mn = 2e-3, mt = 5e-3;
    const BondResult r = evaluateState(fn, ft, mn, mt, BreakageStress::kSigned);
    const double e = fn * fn / (2 * kSn * kA) + ft * ft / (2 * kSt * kA) +
                     mn * mn / (2 * kSt * kJ) + mt * mt / (2 * kSn * kI);
    EXPECT_NEAR(r.elastic_energy / e, 1.0, kTol);
    // Independently: a spring loaded from zero by the increments stores the work 1/2 k x^2.
    const double x = 2e-5, dt = 1e-6; // m, s: one step at v = x / dt
    const BondResult one = ParallelBond::evaluate(
        skinBond(), BondSwitches{}, input((x / dt) * kT1, Vec3::Zero(), dt), stateAlong(kN));
    EXPECT_NEAR(one.elastic_energy / (0.5 * kSt * kA * x * x), 1.0, kTol);
}

TEST(ParallelBondKernel, BreakModeSelection)
{
    const BondParams p = skinBond();
    const double sc = p.sigma_crit, tc = p.tau_crit, d = 4e-3, far = 13e-3;
    BondSwitches sgn, mag;
    mag.breakage = BreakageStress::kMagnitude;
    EXPECT_EQ(ParallelBond::breakMode(p, sgn, 0.5 * sc, 0.5 * tc, d), BondBreakMode::kIntact);
    EXPECT_EQ(ParallelBond::breakMode(p, sgn, sc, tc, d), BondBreakMode::kIntact)
        << "breakage needs stress strictly above critical";
    EXPECT_EQ(ParallelBond::breakMode(p, sgn, 1.01 * sc, 0.5 * tc, d), BondBreakMode::kTensile);
    EXPECT_EQ(ParallelBond::breakMode(p, sgn, 0.5 * sc, 1.01 * tc, d), BondBreakMode::kShear);
    // Both exceeded: the larger ratio names the mode.
    EXPECT_EQ(ParallelBond::breakMode(p, sgn, 1.5 * sc, 1.2 * tc, d), BondBreakMode::kTensile);
    EXPECT_EQ(ParallelBond::breakMode(p, sgn, 1.2 * sc, 1.5 * tc, d), BondBreakMode::kShear);
    // Compression: signed never fails in tension; magnitude tests |sigma|.
    EXPECT_EQ(ParallelBond::breakMode(p, sgn, -2.0 * sc, 0.0, d), BondBreakMode::kIntact);
    EXPECT_EQ(ParallelBond::breakMode(p, mag, -2.0 * sc, 0.0, d), BondBreakMode::kTensile);
    EXPECT_EQ(ParallelBond::breakMode(p, mag, -0.9 * sc, 0.0, d), BondBreakMode::kIntact);
    // Separation beyond max_distance, unless a stress criterion already names the break.
    EXPECT_EQ(ParallelBond::breakMode(p, sgn, 0.0, 0.0, far), BondBreakMode::kSeparation);
    EXPECT_EQ(ParallelBond::breakMode(p, sgn, 0.0, 0.0, p.max_distance), BondBreakMode::kIntact);
    EXPECT_EQ(ParallelBond::breakMode(p, sgn, 1.01 * sc, 0.0, far), BondBreakMode::kTensile);
    // evaluate() reports the same mode for a state beyond sigma_c.
    const double fn = 1.01 * sc * kA;
    EXPECT_EQ(evaluateState(fn, 0, 0, 0, BreakageStress::kSigned).mode, BondBreakMode::kTensile);
    EXPECT_EQ(evaluateState(-fn, 0, 0, 0, BreakageStress::kSigned).mode, BondBreakMode::kIntact);
    EXPECT_EQ(evaluateState(-fn, 0, 0, 0, BreakageStress::kMagnitude).mode,
              BondBreakMode::kTensile);
    EXPECT_EQ(evaluateState(0, 0, 0, 0, BreakageStress::kSigned, far).mode,
              BondBreakMode::kSeparation);
}

/// An old state consistent with normal n0 and a new normal n1 = R(axis, angle) n0.
struct Rotated
{
    BondState old;
    Vec3 axis, n1;
    double angle;
};

Rotated rotatedCase(double angle = 0.05)
{
    Rotated c;
    c.old = stateAlong(kN);
    c.old.normal_force = -12.0 * kN;
    c.old.shear_force = 3.0 * kT1 + 4.0 * kT2;
    c.old.twist_moment = 2e-3 * kN;
    c.old.bend_moment = -6e-3 * kT1 + 1e-3 * kT2;
    c.axis = (0.3 * kT1 + 0.9 * kT2).normalized(); // perpendicular to n0: shortest rotation
    c.angle = angle;
    c.n1 = rodrigues(kN, c.axis, c.angle);
    return c;
}

/// corotate() against Rodrigues' rotations computed here: the normal turned by `angle` about an
/// axis normal to it, then a twist of `twist` rad about the new normal.
void expectCorotation(double angle, double twist)
{
    SCOPED_TRACE(fmt::format("angle {} rad, twist {} rad", angle, twist));
    const Rotated c = rotatedCase(angle);
    const double dt = 1e-4, spin = twist / dt; // rad/s about n1
    const BondState s = ParallelBond::corotate(c.old, c.n1, spin * c.n1, dt);
    // Lengths are preserved (1e-14 relative: a rotation and a projection).
    EXPECT_NEAR(s.normal_force.norm() / c.old.normal_force.norm(), 1.0, 1e-14);
    EXPECT_NEAR(s.shear_force.norm() / c.old.shear_force.norm(), 1.0, 1e-14);
    EXPECT_NEAR(s.twist_moment.norm() / c.old.twist_moment.norm(), 1.0, 1e-14);
    EXPECT_NEAR(s.bend_moment.norm() / c.old.bend_moment.norm(), 1.0, 1e-14);
    // Normal parts lie along n1, tangential ones in its plane.
    EXPECT_LT(s.normal_force.cross(c.n1).norm(), 1e-14 * 12.0);
    EXPECT_LT(std::abs(s.shear_force.dot(c.n1)), 1e-14 * 5.0);
    EXPECT_LT(std::abs(s.bend_moment.dot(c.n1)), 1e-14 * 6.1e-3);
    // And they are the old vectors turned with the pair: about `axis` by `angle`, then about
    // n1 by spin * dt (Rodrigues, independent of the kernel's formulas).
    auto turn = [&](const Vec3& v)
    { return rodrigues(rodrigues(v, c.axis, c.angle), c.n1, twist); };
    expectVec(s.normal_force, turn(c.old.normal_force), 12.0, "F_n");
    expectVec(s.shear_force, turn(c.old.shear_force), 5.0, "F_t");
    expectVec(s.twist_moment, turn(c.old.twist_moment), 2e-3, "M_n");
    expectVec(s.bend_moment, turn(c.old.bend_moment), 6.1e-3, "M_t");
}

TEST(ParallelBondKernel, CorotatePreservesLengthsAndFollowsThePair)
{
    expectCorotation(0.05, 3e-3); // a twist large enough for libm's sin and cos
}

TEST(ParallelBondKernel, CorotateSmallTwistAndTinyTurn)
{
    expectCorotation(0.05, 2e-6);  // the twist's Taylor polynomials
    expectCorotation(1e-9, -5e-5); // a turn far below any angle a trigonometric form resolves
    expectCorotation(0.0, 0.0);    // nothing: the state as it was
}

TEST(ParallelBondKernel, CorotateLargeTurnTakesTheGeneralForm)
{
    expectCorotation(2.6, 3e-3); // 149 degrees: past the 120 degrees of the Rodrigues form
    expectCorotation(2.0, 3e-3); // 115 degrees: still the Rodrigues form
}

TEST(ParallelBondKernel, RigidRotationLeavesStressesAndEnergyUnchanged)
{
    const Rotated c = rotatedCase();
    BondInput in = input(Vec3::Zero(), Vec3::Zero());
    in.normal = c.n1;
    in.mean_spin = 10.0 * c.n1 + 3.0 * c.axis;
    const BondResult before = ParallelBond::evaluate(
        skinBond(),
        []
        {
            BondSwitches sw;
            sw.rotate_with_pair = false;
            return sw;
        }(),
        input(Vec3::Zero(), Vec3::Zero()), c.old);
    const BondResult after = ParallelBond::evaluate(skinBond(), BondSwitches{}, in, c.old);
    EXPECT_NEAR(after.sigma_max / before.sigma_max, 1.0, 1e-13);
    EXPECT_NEAR(after.tau_max / before.tau_max, 1.0, 1e-13);
    EXPECT_NEAR(after.elastic_energy / before.elastic_energy, 1.0, 1e-13);
    // The normal force is still a compression along the new normal.
    EXPECT_NEAR(after.state.normal_force.dot(c.n1), -12.0, 12.0 * 1e-13);
}

TEST(ParallelBondKernel, FixedFrameKeepsGlobalVectors)
{
    const Rotated c = rotatedCase();
    BondSwitches sw;
    sw.rotate_with_pair = false;
    BondInput in = input(Vec3::Zero(), Vec3::Zero());
    in.normal = c.n1;
    in.mean_spin = 10.0 * c.n1;
    const BondResult r = ParallelBond::evaluate(skinBond(), sw, in, c.old);
    EXPECT_EQ(r.state.normal_force, c.old.normal_force);
    EXPECT_EQ(r.state.shear_force, c.old.shear_force);
    EXPECT_EQ(r.state.twist_moment, c.old.twist_moment);
    EXPECT_EQ(r.state.bend_moment, c.old.bend_moment);
    EXPECT_EQ(r.state.normal_ref, c.n1);
    // The signed stress reads the old force against the new normal: -12 cos(0.05) / A.
    EXPECT_NEAR(r.state.normal_force.dot(c.n1) / (-12.0 * std::cos(c.angle)), 1.0, 1e-13);
}

} // namespace
