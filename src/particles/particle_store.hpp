#pragma once
/// \file
/// Structure-of-arrays particle state. Indices [0, n_owned) are owned particles, followed by
/// ghosts [n_owned, size()). Every per-particle property that a model reads (stiffness,
/// density, radius) is stored per particle, so later issues can vary it along a stalk, at
/// nodes or randomly without touching a kernel.

#include "core/types.hpp"

#include <cstddef>
#include <cstdint>
#include <vector>

namespace stalkdem
{

/// Per-particle motion constraints (bit flags). A constrained degree of freedom follows the
/// prescribed velocity (zero for a clamp) instead of the forces acting on it.
enum MotionFlags : std::uint8_t
{
    kFree = 0,
    kPrescribedTranslation = 1u << 0,
    kPrescribedRotation = 1u << 1,
    /// Held by the feed ([feed]): moves rigidly at its prescribed velocity, and its
    /// interactions with other held particles and with bodies and walls are not evaluated
    /// (the feed rollers carry the stalk; nothing acts inside it). Released for good once it
    /// passes the feed's release plane.
    kHeld = 1u << 2,
    /// Past the outflow plane ([outflow]): frozen where it is and no longer interacting; it
    /// stays in the store so that the discharged mass and fragments can be counted.
    kRetired = 1u << 3,
};

/// Whether two particles with these motion flags interact: not two held ones (they move as
/// one rigid piece) and not a retired one.
inline bool interacts(std::uint8_t a, std::uint8_t b)
{
    return !((a & b & kHeld) || ((a | b) & kRetired));
}

/// Whether the forces move a particle with these flags: not a held one (the feed carries it)
/// nor a retired one (frozen). The integrator skips the others.
inline bool integrated(std::uint8_t m)
{
    return !(m & (kHeld | kRetired));
}

/// Whether walls, bodies and the air act on it: the same particles. Held ones are carried in
/// free space clear of the geometry, retired ones have left it.
inline bool meetsSurroundings(std::uint8_t m)
{
    return integrated(m);
}

struct ParticleStore
{
    // identity and constant properties
    std::vector<GlobalId> gid;
    std::vector<std::int32_t> material;         ///< index into the deck's material table
    std::vector<std::int32_t> group;            ///< index into the deck's group names, -1 if none
    std::vector<double> radius;                 ///< m
    std::vector<double> mass;                   ///< kg
    std::vector<double> inertia;                ///< kg m^2 (solid sphere: 2/5 m r^2)
    std::vector<double> youngs_modulus;         ///< Pa
    std::vector<double> poisson_ratio;          ///< -
    std::vector<double> contact_radius_bonding; ///< m, radius used to find bond partners
    std::vector<double> contact_radius_after;   ///< m, bond survives while d < rc_a + rc_b

    // kinematic state
    std::vector<Vec3> position;         ///< m
    std::vector<Vec3> velocity;         ///< m/s
    std::vector<Vec3> angular_velocity; ///< rad/s

    // motion control
    std::vector<std::uint8_t> motion;      ///< MotionFlags
    std::vector<Vec3> prescribed_velocity; ///< m/s, used where kPrescribedTranslation
    std::vector<Vec3> prescribed_omega;    ///< rad/s, used where kPrescribedRotation
    std::vector<Vec3> external_force;      ///< N, constant applied load
    std::vector<Vec3> external_force_rate; ///< N/s, load ramp (force = f0 + rate * t)

    // per-step accumulators (never communicated as state)
    std::vector<Vec3> force;  ///< N, total force of the last evaluation
    std::vector<Vec3> torque; ///< N m

    std::size_t n_owned = 0;

    std::size_t size() const { return gid.size(); }
    std::size_t ghosts() const { return size() - n_owned; }

    /// Append one owned particle; derived fields (mass, inertia) come from density.
    std::size_t add(GlobalId id, int mat, double r, double density, double E, double nu,
                    const Vec3& x, const Vec3& v = Vec3::Zero(), const Vec3& w = Vec3::Zero());

    void reserve(std::size_t n);

    /// Calls f(name, field of s...) for every per-particle array of the stores s, in a fixed
    /// order: the one list that copies and checkpoints walk, so that no field can be forgotten.
    template <class F, class... S> static void fields(F&& f, S&... s)
    {
        f("gid", s.gid...);
        f("material", s.material...);
        f("group", s.group...);
        f("radius", s.radius...);
        f("mass", s.mass...);
        f("inertia", s.inertia...);
        f("youngs_modulus", s.youngs_modulus...);
        f("poisson_ratio", s.poisson_ratio...);
        f("contact_radius_bonding", s.contact_radius_bonding...);
        f("contact_radius_after", s.contact_radius_after...);
        f("position", s.position...);
        f("velocity", s.velocity...);
        f("angular_velocity", s.angular_velocity...);
        f("motion", s.motion...);
        f("prescribed_velocity", s.prescribed_velocity...);
        f("prescribed_omega", s.prescribed_omega...);
        f("external_force", s.external_force...);
        f("external_force_rate", s.external_force_rate...);
        f("force", s.force...);
        f("torque", s.torque...);
    }
};

} // namespace stalkdem
