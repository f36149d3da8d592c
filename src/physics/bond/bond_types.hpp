#pragma once
/// \file
/// Input, parameters, state and result of one bond evaluation, shared by all bond models.

#include "core/types.hpp"
#include "particles/bond_store.hpp"

namespace stalkdem::physics
{

/// How the breakage test reads the bond's normal force. EDEM documents the stress formula but
/// not the sign convention; both are offered (docs/guides: peers_and_edem_bonding.md, 1.2).
enum class BreakageStress
{
    kSigned,    ///< Potyondy & Cundall 2004: sigma = F_n/A + |M_t| R/I, tension > 0 (default)
    kMagnitude, ///< EDEM API example: sigma = -|F_n|/A + |M_t| R/I, test |sigma| > sigma_c
};

/// How a softening bond's strength falls with its dissipated work W (SofteningBond).
enum class SofteningLaw
{
    kExponential, ///< s = 1 - W / (G_f A): force decays exponentially with the opening (default)
    kLinear,      ///< s = sqrt(1 - W / (G_f A)): force falls linearly to zero (Hillerborg 1976)
};

/// Undocumented EDEM choices, each a deck switch ([bonding] in runs/README.md), and the
/// softening law of softening bonds.
struct BondSwitches
{
    BreakageStress breakage = BreakageStress::kSigned;
    bool rotate_with_pair = true;     ///< rotate stored force/moment vectors with the pair
    bool moments_on_particles = true; ///< apply twisting/bending moments to the particles
    SofteningLaw softening = SofteningLaw::kExponential;
};

struct BondParams
{
    double normal_stiffness = 0; ///< S_n, N/m^3
    double shear_stiffness = 0;  ///< S_t, N/m^3
    double sigma_crit = 0;       ///< Pa
    double tau_crit = 0;         ///< Pa
    double disk_radius = 0;      ///< R_B, m
    double max_distance = 0;     ///< m, bond ends beyond this centre distance
    double fracture_energy = 0;  ///< J/m^2, softening bonds only (0 = brittle)
};

struct BondState
{
    Vec3 normal_force = Vec3::Zero(); ///< N, on particle a
    Vec3 shear_force = Vec3::Zero();  ///< N, on particle a
    Vec3 twist_moment = Vec3::Zero(); ///< N m, on particle a
    Vec3 bend_moment = Vec3::Zero();  ///< N m, on particle a
    Vec3 normal_ref = Vec3::UnitX();  ///< unit normal a->b at the last evaluation
    double dissipated = 0;            ///< J, work dissipated by softening so far
};

struct BondInput
{
    Vec3 normal;         ///< current unit normal a->b
    double distance = 0; ///< m, centre distance
    double arm_a = 0;    ///< m, centre of a to the bond's contact point
    double arm_b = 0;    ///< m, centre of b to the contact point
    Vec3 rel_velocity;   ///< m/s, contact-point velocity of b minus a
    Vec3 rel_omega;      ///< rad/s, omega_b - omega_a
    Vec3 mean_spin;      ///< rad/s, (omega_a + omega_b) / 2, for co-rotation of the frame
    double dt = 0;       ///< s
};

struct BondResult
{
    BondState state;
    Vec3 force_a = Vec3::Zero();  ///< N, total bond force on a (b receives -force_a)
    Vec3 torque_a = Vec3::Zero(); ///< N m
    Vec3 torque_b = Vec3::Zero(); ///< N m
    double sigma_max = 0;         ///< Pa
    double tau_max = 0;           ///< Pa
    double elastic_energy = 0;    ///< J
    double dissipated_step = 0;   ///< J, work dissipated by softening in this evaluation
    BondBreakMode mode = BondBreakMode::kIntact;
};

} // namespace stalkdem::physics
