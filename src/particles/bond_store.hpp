#pragma once
/// \file
/// Structure-of-arrays bond state for the parallel-bond (Potyondy & Cundall 2004) family.
/// Each bond joins particles a and b with gid[a] < gid[b]; its stiffness, strength and
/// geometry are per bond so that later issues can vary them without touching the kernel.

#include "core/types.hpp"

#include <cstddef>
#include <cstdint>
#include <vector>

namespace stalkdem
{

enum class BondBreakMode : std::uint8_t
{
    kIntact = 0,
    kTensile = 1,    ///< maximum normal stress exceeded the critical normal stress
    kShear = 2,      ///< maximum shear stress exceeded the critical shear stress
    kSeparation = 3, ///< centre distance grew beyond the after-bonding contact radii
    /// Not broken: one of its particles was retired past the outflow ([outflow]), so the bond is
    /// no longer evaluated; kept (and written to snapshots) so discharged fragments stay whole.
    kDischarged = 4,
};

/// Local index of a bond's particle that this rank does not hold (a broken bond's partner
/// may leave the ghost range; the bond stays a record on the rank of the other particle).
inline constexpr std::size_t kNoParticle = static_cast<std::size_t>(-1);

struct BondStore
{
    std::vector<GlobalId> gid_a, gid_b; ///< gid_a < gid_b
    std::vector<std::size_t> a, b;      ///< local particle indices, refreshed after migration

    // per-bond parameters
    std::vector<double> normal_stiffness; ///< N/m^3, stiffness per unit area (EDEM "S_n")
    std::vector<double> shear_stiffness;  ///< N/m^3, "S_t"
    std::vector<double> sigma_crit;       ///< Pa, critical normal stress
    std::vector<double> tau_crit;         ///< Pa, critical shear stress
    std::vector<double> disk_radius;      ///< m, bonded-disk radius R_B
    std::vector<double> max_distance;     ///< m, rc_after_a + rc_after_b
    std::vector<double> fracture_energy;  ///< J/m^2, softening bonds; 0 = brittle

    // per-bond state (force and moments acting on particle a; b receives the opposite)
    std::vector<Vec3> normal_force;   ///< N
    std::vector<Vec3> shear_force;    ///< N
    std::vector<Vec3> twist_moment;   ///< N m
    std::vector<Vec3> bend_moment;    ///< N m
    std::vector<Vec3> normal_ref;     ///< unit normal a->b when the vectors were last rotated
    std::vector<double> sigma_max;    ///< Pa, last evaluated maximum normal stress
    std::vector<double> tau_max;      ///< Pa, last evaluated maximum shear stress
    std::vector<double> formed_time;  ///< s
    std::vector<double> dissipated;   ///< J, work a softening bond has dissipated so far
    std::vector<BondBreakMode> state; ///< kIntact while the bond acts

    std::size_t size() const { return gid_a.size(); }
    std::size_t intact() const;

    struct Params
    {
        double normal_stiffness, shear_stiffness, sigma_crit, tau_crit, disk_radius, max_distance;
        double fracture_energy = 0.0;
    };
    /// Calls f(name, field of s...) for every per-bond array except the local indices a, b
    /// (which belong to one rank's listing), in a fixed order.
    template <class F, class... S> static void fields(F&& f, S&... s)
    {
        f("gid_a", s.gid_a...);
        f("gid_b", s.gid_b...);
        f("normal_stiffness", s.normal_stiffness...);
        f("shear_stiffness", s.shear_stiffness...);
        f("sigma_crit", s.sigma_crit...);
        f("tau_crit", s.tau_crit...);
        f("disk_radius", s.disk_radius...);
        f("max_distance", s.max_distance...);
        f("fracture_energy", s.fracture_energy...);
        f("normal_force", s.normal_force...);
        f("shear_force", s.shear_force...);
        f("twist_moment", s.twist_moment...);
        f("bend_moment", s.bend_moment...);
        f("normal_ref", s.normal_ref...);
        f("sigma_max", s.sigma_max...);
        f("tau_max", s.tau_max...);
        f("formed_time", s.formed_time...);
        f("dissipated", s.dissipated...);
        f("state", s.state...);
    }

    /// Append a stress-free bond between local particles ia, ib (gid ga < gb).
    std::size_t add(GlobalId ga, GlobalId gb, std::size_t ia, std::size_t ib, const Params& p,
                    const Vec3& normal, double time);
};

} // namespace stalkdem
