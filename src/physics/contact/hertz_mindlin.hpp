#pragma once
/// \file
/// Hertz-Mindlin (no slip) contact as EDEM defines it (Altair EDEM help, "Hertz-Mindlin (no
/// slip)"; equations after Hertz 1882, Mindlin 1949, Tsuji et al. 1992):
///   F_n   = 4/3 E* sqrt(R*) delta^(3/2)
///   F_n^d = -2 sqrt(5/6) beta sqrt(S_n m*) v_n,    S_n = 2 E* sqrt(R* delta)
///   F_t   = -S_t delta_t,                          S_t = 8 G* sqrt(R* delta)
///   F_t^d = -2 sqrt(5/6) beta sqrt(S_t m*) v_t
///   |F_t + F_t^d| <= mu_s F_n                      (Coulomb)
///   tau_r = -mu_r F_n R_i omega_i / |omega_i|      (EDEM's constant directional torque)

#include "physics/contact/contact_types.hpp"
#include "physics/materials.hpp"

#include <Eigen/Geometry> // Vec3::cross

#include <algorithm>
#include <cmath>
#include <string_view>

namespace stalkdem::physics
{

struct HertzMindlin
{
    static constexpr std::string_view name = "hertz_mindlin";

    /// \param history tangential spring displacement of j relative to i from the last step
    static ContactResult evaluate(const PairProperties& p, const ContactInput& in,
                                  const Vec3& history)
    {
        constexpr double kDampingFactor = 1.8257418583505538; // 2 sqrt(5/6), EDEM / Tsuji
        ContactResult r;
        const Vec3& n = in.normal;
        const double sqrt_rd = std::sqrt(p.eff_radius * in.overlap);
        const double sn = 2.0 * p.eff_youngs * sqrt_rd;
        const double st = 8.0 * p.eff_shear * sqrt_rd;
        const double vn = in.rel_velocity.dot(n);
        const Vec3 vt = in.rel_velocity - vn * n;

        // Normal: repulsive elastic part plus viscous part; beta <= 0, approach has vn < 0.
        const double fn_el = 2.0 / 3.0 * sn * in.overlap; // = 4/3 E* sqrt(R*) delta^1.5
        const double cn = -kDampingFactor * p.beta * std::sqrt(sn * p.eff_mass);
        const double fn = fn_el - cn * vn;

        // Tangential: rotate the old spring into the current tangent plane keeping its length
        // (rigid-body rotation of the pair must not change the stored force), then add v_t dt.
        const Vec3 carried = projectTangent(history, n);
        Vec3 disp = carried + vt * in.dt;
        const double ct = -kDampingFactor * p.beta * std::sqrt(st * p.eff_mass);
        Vec3 ft = -st * disp - ct * vt; // on j
        const double limit = p.friction * std::max(fn, 0.0);
        double tangential_loss = ct * vt.squaredNorm() * in.dt;
        const double ft_norm = ft.norm();
        if (ft_norm > limit)
        {
            // Sliding: scale the total tangential force to the Coulomb limit, and let the
            // spring alone carry it. Resetting the spring so that spring + damping give the
            // limit (as LIGGGHTS does) leaves a spring pointing along the slip whenever the
            // damping part exceeds the limit (at contact onset); S_t ~ delta^1/2 then outgrows
            // c_t ~ delta^1/4 and friction pushes along the slip for many steps, which made
            // damped oblique impacts (Chung & Ooi test 6, e = 0.5) 10-16 % off and dt-dependent.
            // The loss is the work the bodies lost to the force (-ft . vt dt) less what the
            // spring stored.
            const double ratio = ft_norm > 0.0 ? limit / ft_norm : 0.0;
            ft *= ratio;
            disp = st > 0.0 ? Vec3(-ft / st) : Vec3::Zero();
            tangential_loss =
                -ft.dot(vt) * in.dt - 0.5 * st * (disp.squaredNorm() - carried.squaredNorm());
        }

        r.force = -fn * n - ft; // on i
        r.normal_force = fn;
        r.tangential_disp = disp;
        const Vec3 ft_i = -ft;
        r.torque_i = in.arm_i * n.cross(ft_i);
        r.torque_j = in.arm_j * n.cross(ft_i);
        if (p.rolling_friction > 0.0)
        {
            r.torque_i += rollingTorque(p.rolling_friction * fn_el * in.arm_i, in.omega_i);
            r.torque_j += rollingTorque(p.rolling_friction * fn_el * in.arm_j, in.omega_j);
        }
        r.elastic_energy = 0.4 * fn_el * in.overlap + 0.5 * st * disp.squaredNorm();
        r.dissipated = cn * vn * vn * in.dt + tangential_loss;
        return r;
    }

    /// Remove the normal component of v and restore its length (no-op for v = 0).
    static Vec3 projectTangent(const Vec3& v, const Vec3& n)
    {
        const double len2 = v.squaredNorm();
        if (len2 == 0.0)
            return v;
        Vec3 t = v - v.dot(n) * n;
        const double tl2 = t.squaredNorm();
        return tl2 > 0.0 ? Vec3(t * std::sqrt(len2 / tl2)) : Vec3::Zero();
    }

    /// EDEM's rolling friction: a torque of constant magnitude opposing the particle's own spin.
    static Vec3 rollingTorque(double magnitude, const Vec3& omega)
    {
        const double w = omega.norm();
        return w > 1e-12 ? Vec3(-magnitude / w * omega) : Vec3::Zero();
    }
};

} // namespace stalkdem::physics
