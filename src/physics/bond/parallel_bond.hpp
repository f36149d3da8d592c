#pragma once
/// \file
/// Parallel bond of Potyondy & Cundall (2004, Int. J. Rock Mech. Min. Sci. 41, 1329) as EDEM's
/// "Hertz-Mindlin with Bonding" implements it (Altair EDEM help, Bonding model; EDEM API
/// example CBonded.cpp). Incremental, starting stress-free at the bond formation time:
///   dF_n = -v_n S_n A dt      dF_t = -v_t S_t A dt
///   dM_n = -w_n S_t J dt      dM_t = -w_t S_n (J/2) dt,     A = pi R_B^2, J = pi R_B^4 / 2
/// (signs here are for the force on a with v, w of b relative to a), and breaks when
///   sigma_max = F_n/A + |M_t| R_B / (J/2) > sigma_c   or   tau_max = |F_t|/A + |M_n| R_B/J >
///   tau_c.

#include "physics/bond/bond_types.hpp"

#include <Eigen/Geometry>

#include <cmath>
#include <numbers>
#include <string_view>
#include <utility>

namespace stalkdem::physics
{

struct ParallelBond
{
    static constexpr std::string_view name = "parallel_bond";

    static BondResult evaluate(const BondParams& p, const BondSwitches& sw, const BondInput& in,
                               const BondState& old)
    {
        const double rb = p.disk_radius;
        const double area = std::numbers::pi * rb * rb;
        const double polar = 0.5 * std::numbers::pi * rb * rb * rb * rb; // J
        const double inertia = 0.5 * polar;                              // I = J/2
        const Vec3& n = in.normal;

        BondResult r;
        r.state = sw.rotate_with_pair ? corotate(old, n, in.mean_spin, in.dt) : old;
        r.state.normal_ref = n;

        const double vn = in.rel_velocity.dot(n);
        const Vec3 vt = in.rel_velocity - vn * n;
        const double wn = in.rel_omega.dot(n);
        const Vec3 wt = in.rel_omega - wn * n;
        r.state.normal_force += (p.normal_stiffness * area * vn * in.dt) * n;
        r.state.shear_force += (p.shear_stiffness * area * in.dt) * vt;
        r.state.twist_moment += (p.shear_stiffness * polar * wn * in.dt) * n;
        r.state.bend_moment += (p.normal_stiffness * inertia * in.dt) * wt;

        const BondState& s = r.state;
        r.force_a = s.normal_force + s.shear_force;
        // Shear force acts at the contact point: lever arms arm_a, arm_b along n.
        r.torque_a = in.arm_a * n.cross(s.shear_force);
        r.torque_b = in.arm_b * n.cross(s.shear_force);
        if (sw.moments_on_particles)
        {
            const Vec3 m = s.twist_moment + s.bend_moment;
            r.torque_a += m;
            r.torque_b -= m;
        }

        stresses(sw, s, n, area, polar, inertia, rb, r);
        r.elastic_energy = 0.5 * (s.normal_force.squaredNorm() / (p.normal_stiffness * area) +
                                  s.shear_force.squaredNorm() / (p.shear_stiffness * area) +
                                  s.twist_moment.squaredNorm() / (p.shear_stiffness * polar) +
                                  s.bend_moment.squaredNorm() / (p.normal_stiffness * inertia));
        r.mode = breakMode(p, sw, r.sigma_max, r.tau_max, in.distance);
        return r;
    }

    /// Maximum normal and shear stress on the bonded disk. Tension is positive: the force on
    /// a points toward b (+n) when the bond is stretched.
    static void stresses(const BondSwitches& sw, const BondState& s, const Vec3& n, double area,
                         double polar, double inertia, double rb, BondResult& r)
    {
        const double bend = s.bend_moment.norm() * rb / inertia;
        r.tau_max = s.shear_force.norm() / area + s.twist_moment.norm() * rb / polar;
        if (sw.breakage == BreakageStress::kSigned)
            r.sigma_max = s.normal_force.dot(n) / area + bend;
        else
            r.sigma_max = -s.normal_force.norm() / area + bend;
    }

    /// sigma / sigma_c (as the breakage switch reads sigma) and tau / tau_c.
    static std::pair<double, double> stressRatios(const BondParams& p, const BondSwitches& sw,
                                                  double sigma, double tau)
    {
        return {(sw.breakage == BreakageStress::kSigned ? sigma : std::abs(sigma)) / p.sigma_crit,
                tau / p.tau_crit};
    }

    static BondBreakMode breakMode(const BondParams& p, const BondSwitches& sw, double sigma,
                                   double tau, double distance)
    {
        const auto [s_ratio, t_ratio] = stressRatios(p, sw, sigma, tau);
        if (s_ratio > 1.0 || t_ratio > 1.0)
            return s_ratio >= t_ratio ? BondBreakMode::kTensile : BondBreakMode::kShear;
        if (distance > p.max_distance)
            return BondBreakMode::kSeparation;
        return BondBreakMode::kIntact;
    }

    /// Rotate the stored vectors with the pair: the shortest rotation taking the old normal m
    /// to the new one n, then the mean spin about n over the step; finally project each vector
    /// back onto its normal / tangential subspace so round-off cannot mix them.
    /// The shortest rotation is Rodrigues' formula in the form R x = x + v x x + v x (v x x) /
    /// (1 + c), v = m x n, c = m . n: no trigonometry, and exact however small the angle. The
    /// normal parts need no rotation at all: R m = n, so they keep their component along m.
    static BondState corotate(const BondState& s, const Vec3& n, const Vec3& spin, double dt)
    {
        const Vec3& m = s.normal_ref;
        const double c = m.dot(n);
        if (!(c > -0.5))
            return corotateLarge(s, n, spin, dt); // turned by over 120 degrees in one step
        const Vec3 v = m.cross(n);
        const double inv = 1.0 / (1.0 + c);
        const auto align = [&](const Vec3& x)
        {
            const Vec3 vx = v.cross(x);
            return Vec3(x + vx + inv * v.cross(vx));
        };
        const std::pair<double, double> sc = sinCos(spin.dot(n) * dt);
        const double sin_t = sc.first, cos_t = sc.second; // plain names: lambdas capture them
        const auto tangential = [&](const Vec3& x)
        {
            Vec3 t = align(x);
            t -= t.dot(n) * n;
            t = cos_t * t + sin_t * n.cross(t); // the twist about n, of a vector normal to n
            return Vec3(t - t.dot(n) * n);
        };
        BondState o = s;
        o.normal_force = m.dot(s.normal_force) * n;
        o.twist_moment = m.dot(s.twist_moment) * n;
        o.shear_force = tangential(s.shear_force);
        o.bend_moment = tangential(s.bend_moment);
        return o;
    }

    /// sin and cos of the per-step twist angle: below 1e-4 rad the Taylor polynomials are
    /// exact to double precision (the next terms are below 1e-18 of the value), above it libm.
    static std::pair<double, double> sinCos(double a)
    {
        if (std::abs(a) < 1e-4)
        {
            const double a2 = a * a;
            return {a * (1.0 - a2 / 6.0), 1.0 - 0.5 * a2 * (1.0 - a2 / 12.0)};
        }
        return {std::sin(a), std::cos(a)};
    }

    /// The general form, with rotation matrices, for a normal that turned by more than 120
    /// degrees in one step (where 1 / (1 + c) loses precision).
    static BondState corotateLarge(const BondState& s, const Vec3& n, const Vec3& spin, double dt)
    {
        const Eigen::Matrix3d rot = twist(n, spin.dot(n) * dt) * align(s.normal_ref, n);
        BondState o = s;
        o.normal_force = n * n.dot(rot * s.normal_force);
        o.twist_moment = n * n.dot(rot * s.twist_moment);
        const Vec3 ft = rot * s.shear_force;
        const Vec3 mt = rot * s.bend_moment;
        o.shear_force = ft - ft.dot(n) * n;
        o.bend_moment = mt - mt.dot(n) * n;
        return o;
    }

    static Eigen::Matrix3d align(const Vec3& from, const Vec3& to)
    {
        const Vec3 axis = from.cross(to);
        const double s = axis.norm();
        const double c = from.dot(to);
        if (s < 1e-300)
            return Eigen::Matrix3d::Identity();
        return Eigen::AngleAxisd(std::atan2(s, c), axis / s).toRotationMatrix();
    }

    static Eigen::Matrix3d twist(const Vec3& n, double angle)
    {
        return Eigen::AngleAxisd(angle, n).toRotationMatrix();
    }
};

} // namespace stalkdem::physics
