#pragma once
/// \file
/// Shared inputs of the micro-benchmarks: a seeded random unit vector and a jittered FCC pile
/// of touching spheres (the packing of runs/bench/make_pile.py, at a chosen size).

#include "particles/particle_store.hpp"

#include <cmath>
#include <random>

namespace stalkdem::bench
{

inline Vec3 randomUnit(std::mt19937_64& rng)
{
    std::normal_distribution<double> g(0.0, 1.0);
    Vec3 v(g(rng), g(rng), g(rng));
    return v.normalized();
}

/// FCC packing of 4 * cells^3 spheres of radius r (nearest neighbours just touching), each
/// centre jittered by up to `jitter` per coordinate; the pile benchmark's material by default
/// (E = 1e7 Pa, nu = 0.3, rho = 250 kg/m^3, the drum reference case).
inline ParticleStore fccPile(int cells, double r = 0.002, double jitter = 0.25e-6, double E = 1e7,
                             double nu = 0.3, double rho = 250.0)
{
    ParticleStore p;
    p.reserve(static_cast<std::size_t>(4 * cells * cells * cells));
    std::mt19937_64 rng(12345);
    std::uniform_real_distribution<double> u(-jitter, jitter);
    const double half = std::sqrt(2.0) * r; // half the cubic cell edge a = sqrt(2) * 2r
    GlobalId id = 1;
    for (int k = 0; k < 2 * cells; ++k)
        for (int j = 0; j < 2 * cells; ++j)
            for (int i = 0; i < 2 * cells; ++i)
                if ((i + j + k) % 2 == 0)
                {
                    const Vec3 x(r + half * i + u(rng), r + half * j + u(rng),
                                 r + half * k + u(rng));
                    p.add(id++, 0, r, rho, E, nu, x);
                }
    return p;
}

} // namespace stalkdem::bench
