#pragma once
/// \file
/// Bit-for-bit comparison of two simulation states (tests): every particle and bond array,
/// every contact spring, the body dynamics. Both states must be in canonical (gid) order, as
/// codec::merge() leaves them.

#include "sim/state.hpp"

#include <gtest/gtest.h>

#include <cstring>
#include <vector>

namespace stalkdem::test
{

template <class T> bool sameBits(const std::vector<T>& a, const std::vector<T>& b)
{
    return a.size() == b.size() &&
           std::memcmp(static_cast<const void*>(a.data()), static_cast<const void*>(b.data()),
                       a.size() * sizeof(T)) == 0;
}

inline bool sameBits(const Vec3& a, const Vec3& b)
{
    return std::memcmp(a.data(), b.data(), 3 * sizeof(double)) == 0;
}

/// The dynamics: positions, velocities, angular velocities, forces, bonds (forces, moments,
/// state), contact springs of pairs, walls and bodies, body poses and rates. Energy tallies
/// are diagnostics summed per rank and are compared by the caller to round-off.
inline void expectSameDynamics(const SimulationState& a, const SimulationState& b)
{
    EXPECT_EQ(a.step, b.step);
    ParticleStore::fields([&](const char* name, const auto& x, const auto& y)
                          { EXPECT_TRUE(sameBits(x, y)) << "particle field " << name; },
                          a.particles, b.particles);
    BondStore::fields([&](const char* name, const auto& x, const auto& y)
                      { EXPECT_TRUE(sameBits(x, y)) << "bond field " << name; },
                      a.bonds, b.bonds);
    ASSERT_EQ(a.pair_history.size(), b.pair_history.size());
    for (std::size_t k = 0; k < a.pair_history.size(); ++k)
    {
        EXPECT_EQ(a.pair_history[k].a, b.pair_history[k].a);
        EXPECT_EQ(a.pair_history[k].b, b.pair_history[k].b);
        EXPECT_TRUE(sameBits(a.pair_history[k].disp, b.pair_history[k].disp))
            << "pair spring " << a.pair_history[k].a << "-" << a.pair_history[k].b;
    }
    ASSERT_EQ(a.wall_history.size(), b.wall_history.size());
    for (std::size_t k = 0; k < a.wall_history.size(); ++k)
    {
        EXPECT_EQ(a.wall_history[k].id, b.wall_history[k].id);
        EXPECT_TRUE(sameBits(a.wall_history[k].disp, b.wall_history[k].disp));
    }
    ASSERT_EQ(a.body_history.size(), b.body_history.size());
    for (std::size_t k = 0; k < a.body_history.size(); ++k)
    {
        EXPECT_EQ(a.body_history[k].id, b.body_history[k].id);
        EXPECT_TRUE(sameBits(a.body_history[k].disp, b.body_history[k].disp));
        EXPECT_TRUE(sameBits(a.body_history[k].normal, b.body_history[k].normal));
    }
    ASSERT_EQ(a.bodies.size(), b.bodies.size());
    for (std::size_t k = 0; k < a.bodies.size(); ++k)
    {
        EXPECT_EQ(std::memcmp(&a.bodies[k].angle, &b.bodies[k].angle, sizeof(double)), 0);
        EXPECT_EQ(std::memcmp(&a.bodies[k].omega, &b.bodies[k].omega, sizeof(double)), 0);
        EXPECT_TRUE(sameBits(a.bodies[k].load.force, b.bodies[k].load.force)) << "body " << k;
        EXPECT_TRUE(sameBits(a.bodies[k].load.torque, b.bodies[k].load.torque)) << "body " << k;
    }
    EXPECT_EQ(a.bonds_broken, b.bonds_broken);
    EXPECT_TRUE(sameBits(a.first_past, b.first_past)) << "first crossing times";
}

} // namespace stalkdem::test
