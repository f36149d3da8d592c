#include "particles/bond_store.hpp"

#include <algorithm>

namespace stalkdem
{

std::size_t BondStore::intact() const
{
    return static_cast<std::size_t>(std::count(state.begin(), state.end(), BondBreakMode::kIntact));
}

std::size_t BondStore::add(GlobalId ga, GlobalId gb, std::size_t ia, std::size_t ib,
                           const Params& p, const Vec3& normal, double time)
{
    gid_a.push_back(ga);
    gid_b.push_back(gb);
    a.push_back(ia);
    b.push_back(ib);
    normal_stiffness.push_back(p.normal_stiffness);
    shear_stiffness.push_back(p.shear_stiffness);
    sigma_crit.push_back(p.sigma_crit);
    tau_crit.push_back(p.tau_crit);
    disk_radius.push_back(p.disk_radius);
    max_distance.push_back(p.max_distance);
    fracture_energy.push_back(p.fracture_energy);
    // EDEM: "After bonding, the forces/torques on the particle are set to zero and are
    // adjusted incrementally every time step", so a new bond is stress-free.
    normal_force.push_back(Vec3::Zero());
    shear_force.push_back(Vec3::Zero());
    twist_moment.push_back(Vec3::Zero());
    bend_moment.push_back(Vec3::Zero());
    normal_ref.push_back(normal);
    sigma_max.push_back(0.0);
    tau_max.push_back(0.0);
    formed_time.push_back(time);
    dissipated.push_back(0.0);
    state.push_back(BondBreakMode::kIntact);
    return gid_a.size() - 1;
}

} // namespace stalkdem
