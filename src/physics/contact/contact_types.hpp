#pragma once
/// \file
/// Input and result of one particle-particle or particle-wall contact evaluation. Every
/// contact model takes a ContactInput and returns a ContactResult; the caller owns storage.

#include "core/types.hpp"

namespace stalkdem::physics
{

struct ContactInput
{
    Vec3 normal;        ///< unit normal from body i to body j
    double overlap = 0; ///< m, r_i + r_j - d (> 0 in contact)
    Vec3 rel_velocity;  ///< m/s, velocity of j's surface minus i's at the contact point
    Vec3 omega_i;       ///< rad/s
    Vec3 omega_j;       ///< rad/s (zero for a wall)
    double arm_i = 0;   ///< m, centre of i to contact point
    double arm_j = 0;   ///< m, centre of j to contact point (0 for a wall)
    double dt = 0;      ///< s
};

struct ContactResult
{
    Vec3 force = Vec3::Zero();           ///< N, on body i (j receives -force)
    Vec3 torque_i = Vec3::Zero();        ///< N m
    Vec3 torque_j = Vec3::Zero();        ///< N m
    Vec3 tangential_disp = Vec3::Zero(); ///< m, updated tangential spring history
    double normal_force = 0;             ///< N, signed total normal force, repulsive > 0
    double elastic_energy = 0;           ///< J, stored in the contact after this step
    double dissipated = 0;               ///< J, lost to damping and slip during this step
};

} // namespace stalkdem::physics
