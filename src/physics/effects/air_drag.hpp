#pragma once
/// \file
/// Air drag on free stalk particles in the crusher: F = 1/2 rho_air C_d pi r^2 |u - v| (u - v)
/// with u the air velocity, still air or a swirl u = swirl * (omega x r) about the rotor axis.
/// C_d is `magnitude` (0: no drag, the baseline).
///
/// Physical basis: straw crushers move light fragments with the rotor's airflow; modelling it
/// changed outlet mass flow by 11.6 % in a straw-crusher CFD-DEM study (Lan et al. 2024, FDMP
/// 20(11) 2565). One-way coupling per particle ignores the sheltering inside a fragment, so it
/// bounds the drag from above for a given C_d; a sphere has C_d of about 0.47 at Re 1e4-1e5
/// (Schlichting, Boundary-Layer Theory).
/// Moves: the crusher's mouth-to-discharge time and throw; none of the fracture tests.

#include "physics/effects/effect_types.hpp"

namespace stalkdem::physics
{

struct AirDrag
{
    static constexpr std::string_view name = "air_drag";
    static constexpr std::string_view summary =
        "drag 1/2 rho C_d pi r^2 |u - v| (u - v) on free particles, C_d = 'magnitude' (sphere "
        "0.47, Schlichting); air still or swirling at 'swirl' x the rotor speed";

    double magnitude = 0;       ///< C_d
    double air_density = 1.204; ///< kg/m^3, dry air at 20 C and 101.325 kPa (ISA)
    double swirl = 0;           ///< air speed as a fraction of the rotor's local speed
    double rotor_rpm = 0;       ///< rev/min of the swirl's rotor
    Vec3 axis_point = Vec3::Zero();
    Vec3 axis = Vec3::UnitY();

    bool enabled() const { return magnitude != 0; }

    Vec3 airVelocity(const Vec3& x) const
    {
        if (swirl == 0)
            return Vec3::Zero();
        const double omega = rotor_rpm * 2.0 * std::acos(-1.0) / 60.0;
        return swirl * omega * axis.normalized().cross(x - axis_point);
    }

    Vec3 force(double radius, const Vec3& x, const Vec3& v) const
    {
        const Vec3 rel = airVelocity(x) - v;
        const double area = std::acos(-1.0) * radius * radius;
        return 0.5 * air_density * magnitude * area * rel.norm() * rel;
    }
};

} // namespace stalkdem::physics
