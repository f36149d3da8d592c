/// \file
/// Tests of the softening bond (physics::SofteningBond): a parallel bond that yields at its
/// critical stress and dissipates up to its fracture energy G_f A (cohesive crack, Hillerborg
/// et al. 1976). Expected values come from its laws, written out here for a bond pulled at
/// constant speed:
///   peak force            sigma_c A (tension) or tau_c A (shear)
///   work done to breakage G_f A once G_f A exceeds the elastic energy at the peak,
///                         F_c^2 / (2 S A); otherwise within a few steps of the brittle peak
///   exponential (default) force = F_c (1 - W / (G_f A)) with the dissipated work W, i.e.
///                         F_c exp(-F_c u / (G_f A)) with the plastic opening u
///   linear                force = F_c (1 - u / u_f), breaking at u_f = 2 G_f A / F_c
///   unloading             the elastic slope S A, no further dissipation.

#include "physics/bond/parallel_bond.hpp"
#include "physics/bond/softening_bond.hpp"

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
using stalkdem::physics::ParallelBond;
using stalkdem::physics::SofteningBond;

constexpr double kPi = std::numbers::pi;

/// Lower-skin bond with the paper's measured strengths (Table 1) and stiffness and disk radius
/// of the calibrated set (runs/paper/calibrated_parameters.json).
BondParams bond(double fracture_energy)
{
    BondParams p;
    p.normal_stiffness = 1.9e11; // N/m^3
    p.shear_stiffness = 1.9e10;  // N/m^3
    p.sigma_crit = 1.4182e8;     // Pa, paper Table 1
    p.tau_crit = 1.243e7;        // Pa, paper Table 1
    p.disk_radius = 0.42e-3;     // m
    p.max_distance = 1.0;        // m: no separation limit in these tests
    p.fracture_energy = fracture_energy;
    return p;
}

double area(const BondParams& p)
{
    return kPi * p.disk_radius * p.disk_radius;
}

BondInput pull(const Vec3& n, const Vec3& v, double dt)
{
    BondInput in;
    in.normal = n;
    in.distance = 4e-3;
    in.arm_a = in.arm_b = 2e-3;
    in.rel_velocity = v;
    in.rel_omega = Vec3::Zero();
    in.mean_spin = Vec3::Zero();
    in.dt = dt;
    return in;
}

struct PullRecord
{
    double peak = 0;       ///< N, largest bond force
    double work = 0;       ///< J, work done on the bond until it broke
    double dissipated = 0; ///< J, sum of dissipated_step plus the elastic energy at breakage
    long steps = 0;        ///< steps until breakage (or the limit)
    BondBreakMode mode = BondBreakMode::kIntact;
};

/// Pulls the bond at velocity v (of b relative to a) until it breaks or max_steps.
template <class Model>
PullRecord pullToBreak(const BondParams& p, const Vec3& v, double dt, long max_steps)
{
    const Vec3 n = Vec3::UnitX();
    BondState s;
    s.normal_ref = n;
    PullRecord rec;
    for (; rec.steps < max_steps; ++rec.steps)
    {
        const double before = (s.normal_force + s.shear_force).dot(v);
        const BondResult r = Model::evaluate(p, BondSwitches{}, pull(n, v, dt), s);
        // The force on a points along the pull; the work increment is the mean force
        // (trapezoid) times the displacement v dt.
        rec.work += 0.5 * (before + r.force_a.dot(v)) * dt;
        rec.dissipated += r.dissipated_step;
        if (r.mode != BondBreakMode::kIntact)
        {
            rec.dissipated += r.elastic_energy;
            rec.mode = r.mode;
            return rec;
        }
        rec.peak = std::max(rec.peak, r.force_a.norm());
        s = r.state;
    }
    return rec;
}

TEST(SofteningBond, ZeroFractureEnergyIsParallelBondBitForBit)
{
    const BondParams p = bond(0.0);
    BondState a, b;
    a.normal_ref = b.normal_ref = Vec3::UnitX();
    for (int k = 0; k < 4000; ++k)
    {
        // A tumbling, stretching pair: every increment and the co-rotation are exercised.
        BondInput in = pull(Vec3(std::cos(1e-4 * k), std::sin(1e-4 * k), 0.0),
                            Vec3(1e-3, 2e-3 * std::sin(0.01 * k), 1e-3), 1e-6);
        in.rel_omega = Vec3(0.3, -0.2, 0.5 * std::cos(0.02 * k));
        in.mean_spin = Vec3(0.1, 0.0, 1.0);
        const BondResult ra = ParallelBond::evaluate(p, BondSwitches{}, in, a);
        const BondResult rb = SofteningBond::evaluate(p, BondSwitches{}, in, b);
        ASSERT_EQ(ra.mode, rb.mode) << "step " << k;
        ASSERT_EQ(ra.force_a, rb.force_a) << "step " << k;
        ASSERT_EQ(ra.torque_a, rb.torque_a) << "step " << k;
        ASSERT_EQ(ra.torque_b, rb.torque_b) << "step " << k;
        ASSERT_EQ(ra.elastic_energy, rb.elastic_energy) << "step " << k;
        ASSERT_EQ(rb.dissipated_step, 0.0);
        if (ra.mode != BondBreakMode::kIntact)
            break;
        a = ra.state;
        b = rb.state;
    }
}

TEST(SofteningBond, TensionPeaksAtCriticalStressAndDissipatesFractureEnergy)
{
    const double gf = 2e5; // J/m^2: G_f A = 0.11 J, four times the elastic energy at the peak
    const BondParams p = bond(gf);
    const double a = area(p);
    const double dt = 1e-5, v = 0.01; // force increment per step 1e-4 of the peak
    const PullRecord rec = pullToBreak<SofteningBond>(p, Vec3(v, 0, 0), dt, 200000);
    ASSERT_EQ(rec.mode, BondBreakMode::kTensile);
    EXPECT_NEAR(rec.peak, p.sigma_crit * a, 1e-3 * p.sigma_crit * a);
    EXPECT_NEAR(rec.work, gf * a, 0.01 * gf * a);
    // Energy balance of the kernel itself: what it reports dissipated is the work done.
    EXPECT_NEAR(rec.dissipated, rec.work, 0.005 * rec.work);
    // A brittle bond breaks at the peak with its elastic energy F_c^2 / (2 S_n A): 4x less.
    const PullRecord brittle = pullToBreak<ParallelBond>(p, Vec3(v, 0, 0), dt, 200000);
    const double fc = p.sigma_crit * a;
    EXPECT_NEAR(brittle.work, fc * fc / (2 * p.normal_stiffness * a), 0.01 * brittle.work);
    EXPECT_GT(rec.steps, 3 * brittle.steps);
}

TEST(SofteningBond, ShearPeaksAtCriticalShearStressAndDissipatesFractureEnergy)
{
    const double gf = 2e4; // J/m^2; elastic energy at the shear peak: tau_c^2 / (2 S_t) = 4.1e3
    const BondParams p = bond(gf);
    const double a = area(p);
    const PullRecord rec = pullToBreak<SofteningBond>(p, Vec3(0, 0.01, 0), 1e-5, 400000);
    ASSERT_EQ(rec.mode, BondBreakMode::kShear);
    EXPECT_NEAR(rec.peak, p.tau_crit * a, 1e-3 * p.tau_crit * a);
    EXPECT_NEAR(rec.work, gf * a, 0.01 * gf * a);
}

TEST(SofteningBond, SmallFractureEnergyBreaksAtThePeakLikeParallelBond)
{
    // G_f A below the elastic energy at the peak (5.3e4 J/m^2 here): softening releases more
    // than it may dissipate, so the strength collapses within a few steps of the peak.
    const BondParams p = bond(1e4);
    const PullRecord soft = pullToBreak<SofteningBond>(p, Vec3(0.01, 0, 0), 1e-5, 200000);
    const PullRecord brittle = pullToBreak<ParallelBond>(p, Vec3(0.01, 0, 0), 1e-5, 200000);
    EXPECT_EQ(soft.mode, BondBreakMode::kTensile);
    EXPECT_GE(soft.steps, brittle.steps);
    EXPECT_LE(soft.steps, brittle.steps + 10); // of 7464 steps to the peak
    EXPECT_NEAR(soft.work, brittle.work, 0.01 * brittle.work);
}

TEST(SofteningBond, SoftensWithDissipatedWorkAndUnloadsElastically)
{
    const double gf = 2e5;
    const BondParams p = bond(gf);
    const double a = area(p), fc = p.sigma_crit * a, dt = 1e-5;
    const Vec3 n = Vec3::UnitX();
    BondState s;
    s.normal_ref = n;
    // Stretch until half the capacity is dissipated.
    while (s.dissipated < 0.5 * gf * a)
    {
        const BondResult r = SofteningBond::evaluate(p, BondSwitches{}, pull(n, 0.01 * n, dt), s);
        ASSERT_EQ(r.mode, BondBreakMode::kIntact);
        s = r.state;
    }
    const double f_half = s.normal_force.norm();
    EXPECT_NEAR(f_half, 0.5 * fc, 2e-3 * fc); // s = 1 - W / (G_f A) = 0.5
    // Unload by 100 steps: the force falls by S_n A v dt per step, with no dissipation.
    const double w = s.dissipated;
    for (int k = 0; k < 100; ++k)
        s = SofteningBond::evaluate(p, BondSwitches{}, pull(n, -0.01 * n, dt), s).state;
    const double slope = p.normal_stiffness * a * 0.01 * dt;
    EXPECT_NEAR(f_half - s.normal_force.norm(), 100 * slope, 1e-9 * fc);
    EXPECT_EQ(s.dissipated, w);
}

TEST(SofteningBond, LinearLawBreaksAtHillerborgsOpening)
{
    // s = sqrt(1 - W / (G_f A)): the force falls linearly with the plastic opening u and
    // reaches zero at u_f = 2 G_f A / F_c, where the bond breaks; the work done is G_f A.
    const double gf = 2e5;
    const BondParams p = bond(gf);
    const double a = area(p), fc = p.sigma_crit * a, dt = 1e-5, v = 0.01;
    BondSwitches sw;
    sw.softening = stalkdem::physics::SofteningLaw::kLinear;
    const Vec3 n = Vec3::UnitX();
    BondState s;
    s.normal_ref = n;
    double work = 0, force_half = -1;
    long steps = 0;
    const double u_f = 2 * gf * a / fc;
    for (; steps < 400000; ++steps)
    {
        const double before = s.normal_force.dot(n);
        const BondResult r = SofteningBond::evaluate(p, sw, pull(n, v * n, dt), s);
        const double after = r.mode == BondBreakMode::kIntact ? r.force_a.dot(n) : 0.0;
        work += 0.5 * (before + after) * v * dt;
        if (r.mode != BondBreakMode::kIntact)
        {
            EXPECT_EQ(r.mode, BondBreakMode::kTensile);
            break;
        }
        s = r.state;
        const double u = (steps + 1) * v * dt - s.normal_force.norm() / (p.normal_stiffness * a);
        if (force_half < 0 && u >= 0.5 * u_f)
            force_half = s.normal_force.norm();
    }
    // At breakage the force is zero, so the stretch is the plastic opening alone.
    EXPECT_NEAR(steps * v * dt, u_f, 0.01 * u_f);
    EXPECT_NEAR(work, gf * a, 0.01 * gf * a);
    EXPECT_NEAR(force_half, 0.5 * fc, 0.01 * fc); // linear: half the force at half the opening
}

} // namespace
