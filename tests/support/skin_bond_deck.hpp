#pragma once
/// \file
/// The bonded test material shared by the bond verification tests: one material "skin"
/// (E = 1e8 Pa, nu = 0.3: the Hertz part only matters where spheres touch), its interaction
/// row, the [bonding] table and the [[bonds]] row, as deck text. Each test adds its own
/// [simulation], particles and motions around it.

#include <fmt/format.h>

#include <string>

namespace stalkdem::test
{

struct SkinBondDeck
{
    double density = 1000;               ///< kg/m^3
    double restitution = 0.5;            ///< -
    double bond_time = 0;                ///< s
    double contact_radius = 2.5e-3;      ///< m, at bonding
    double contact_radius_after = 5e-3;  ///< m
    double normal_stiffness = 5.5e9;     ///< N/m^3, paper Table 1 lower skin
    double shear_stiffness = 5.5e8;      ///< N/m^3, paper Table 1 lower skin
    double sigma_c = 1e30, tau_c = 1e30; ///< Pa; unbreakable unless a test sets them
    double disk_radius = 1.1e-3;         ///< m, paper's bonded-disk radius
    std::string breakage = "signed";
    bool rotate_with_pair = true;
    bool moments_on_particles = true;
    double fracture_energy = 0; ///< J/m^2; > 0 only with bond_model = "softening_bond"
};

inline std::string skinBondTables(const SkinBondDeck& d)
{
    return fmt::format(R"(
[[materials]]
name = "skin"
youngs_modulus = 1e8
poisson_ratio = 0.3
density = {:.17g}

[[interactions]]
materials = ["skin", "skin"]
restitution = {:.17g}
friction = 0.5

[bonding]
time = {:.17g}
contact_radius = {:.17g}
contact_radius_after = {:.17g}
breakage = "{}"
rotate_with_pair = {}
moments_on_particles = {}

[[bonds]]
materials = ["skin", "skin"]
normal_stiffness = {:.17g}
shear_stiffness = {:.17g}
critical_normal_stress = {:.17g}
critical_shear_stress = {:.17g}
disk_radius = {:.17g}
fracture_energy = {:.17g}
)",
                       d.density, d.restitution, d.bond_time, d.contact_radius,
                       d.contact_radius_after, d.breakage, d.rotate_with_pair,
                       d.moments_on_particles, d.normal_stiffness, d.shear_stiffness, d.sigma_c,
                       d.tau_c, d.disk_radius, d.fracture_energy);
}

} // namespace stalkdem::test
