#include "particles/particle_store.hpp"

#include <numbers>

namespace stalkdem
{

std::size_t ParticleStore::add(GlobalId id, int mat, double r, double density, double E, double nu,
                               const Vec3& x, const Vec3& v, const Vec3& w)
{
    const double m = density * 4.0 / 3.0 * std::numbers::pi * r * r * r;
    gid.push_back(id);
    material.push_back(mat);
    group.push_back(-1);
    radius.push_back(r);
    mass.push_back(m);
    inertia.push_back(0.4 * m * r * r); // solid sphere
    youngs_modulus.push_back(E);
    poisson_ratio.push_back(nu);
    contact_radius_bonding.push_back(r);
    contact_radius_after.push_back(r);
    position.push_back(x);
    velocity.push_back(v);
    angular_velocity.push_back(w);
    motion.push_back(kFree);
    prescribed_velocity.push_back(Vec3::Zero());
    prescribed_omega.push_back(Vec3::Zero());
    external_force.push_back(Vec3::Zero());
    external_force_rate.push_back(Vec3::Zero());
    force.push_back(Vec3::Zero());
    torque.push_back(Vec3::Zero());
    n_owned = gid.size();
    return gid.size() - 1;
}

void ParticleStore::reserve(std::size_t n)
{
    gid.reserve(n);
    material.reserve(n);
    group.reserve(n);
    radius.reserve(n);
    mass.reserve(n);
    inertia.reserve(n);
    youngs_modulus.reserve(n);
    poisson_ratio.reserve(n);
    contact_radius_bonding.reserve(n);
    contact_radius_after.reserve(n);
    position.reserve(n);
    velocity.reserve(n);
    angular_velocity.reserve(n);
    motion.reserve(n);
    prescribed_velocity.reserve(n);
    prescribed_omega.reserve(n);
    external_force.reserve(n);
    external_force_rate.reserve(n);
    force.reserve(n);
    torque.reserve(n);
}

} // namespace stalkdem
