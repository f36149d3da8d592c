/// \file
/// Throughput of the pure contact and bond kernels on a batch of random but physical inputs
/// (items = kernel evaluations). The batch (4096) fits in L2, so these measure arithmetic,
/// not memory.

#include "bench_common.hpp"

#include "physics/bond/parallel_bond.hpp"
#include "physics/contact/hertz_mindlin.hpp"
#include "physics/materials.hpp"

#include <benchmark/benchmark.h>

#include <numbers>
#include <vector>

namespace
{

using namespace stalkdem;
using namespace stalkdem::physics;

constexpr std::size_t kBatch = 4096;

/// Hertz-Mindlin between two of the pile's spheres (r = 2 mm, E = 1e7 Pa, nu = 0.3,
/// rho = 250 kg/m^3, e = 0.5, mu = 0.5): overlaps up to 2 % of the radius, relative
/// velocities up to 0.1 m/s, tangential springs below the Coulomb limit in most cases.
void BM_HertzMindlinKernel(benchmark::State& state)
{
    const double r = 0.002, m = 250.0 * 4.0 / 3.0 * std::numbers::pi * r * r * r;
    PairProperties pp;
    pp.eff_radius = harmonicPair(r, r);
    pp.eff_mass = harmonicPair(m, m);
    pp.eff_youngs = 1.0 / (2.0 * normalCompliance(1e7, 0.3));
    pp.eff_shear = 1.0 / (2.0 * shearCompliance(1e7, 0.3));
    pp.beta = dampingBeta(0.5);
    pp.friction = 0.5;
    pp.rolling_friction = state.range(0) ? 0.05 : 0.0;
    std::mt19937_64 rng(7);
    std::uniform_real_distribution<double> u(0.0, 1.0);
    std::vector<ContactInput> in(kBatch);
    std::vector<Vec3> hist(kBatch);
    for (std::size_t c = 0; c < kBatch; ++c)
    {
        ContactInput& x = in[c];
        x.normal = bench::randomUnit(rng);
        x.overlap = 0.02 * r * u(rng);
        x.arm_i = x.arm_j = r - 0.5 * x.overlap;
        x.rel_velocity = 0.1 * u(rng) * bench::randomUnit(rng);
        x.omega_i = 10.0 * u(rng) * bench::randomUnit(rng);
        x.omega_j = 10.0 * u(rng) * bench::randomUnit(rng);
        x.dt = 1e-6;
        hist[c] = 1e-6 * u(rng) * bench::randomUnit(rng);
    }
    for (auto _ : state)
        for (std::size_t c = 0; c < kBatch; ++c)
        {
            ContactResult res = HertzMindlin::evaluate(pp, in[c], hist[c]);
            benchmark::DoNotOptimize(res);
        }
    state.SetItemsProcessed(static_cast<std::int64_t>(state.iterations() * kBatch));
    state.SetLabel(state.range(0) ? "contacts, rolling friction" : "contacts");
}
BENCHMARK(BM_HertzMindlinKernel)->Arg(0)->Arg(1);

/// Parallel bond with the paper's lower-skin parameters (Table 1: S_n 5.5e9, S_t 5.5e8 N/m^3,
/// sigma_c 1.4182e8, tau_c 1.243e7 Pa, R_B 1.1 mm) on 4 mm bonds, loaded well below breakage.
void BM_ParallelBondKernel(benchmark::State& state)
{
    const BondParams bp{5.5e9, 5.5e8, 1.4182e8, 1.243e7, 1.1e-3, 0.008};
    BondSwitches sw;
    sw.rotate_with_pair = state.range(0) != 0;
    std::mt19937_64 rng(11);
    std::uniform_real_distribution<double> u(0.0, 1.0);
    std::vector<BondInput> in(kBatch);
    std::vector<BondState> old(kBatch);
    for (std::size_t c = 0; c < kBatch; ++c)
    {
        BondInput& x = in[c];
        x.normal = bench::randomUnit(rng);
        x.distance = 0.004;
        x.arm_a = x.arm_b = 0.002;
        x.rel_velocity = 0.01 * u(rng) * bench::randomUnit(rng);
        x.rel_omega = 1.0 * u(rng) * bench::randomUnit(rng);
        x.mean_spin = 1.0 * u(rng) * bench::randomUnit(rng);
        x.dt = 1e-7;
        BondState& s = old[c];
        // the old normal a little off the new one, stored loads far below breakage
        s.normal_ref = (x.normal + 1e-4 * bench::randomUnit(rng)).normalized();
        s.normal_force = 0.01 * (u(rng) - 0.5) * s.normal_ref;
        const Vec3 t = bench::randomUnit(rng);
        s.shear_force = 0.01 * (t - t.dot(s.normal_ref) * s.normal_ref);
        s.twist_moment = 1e-6 * (u(rng) - 0.5) * s.normal_ref;
        s.bend_moment = 1e-6 * (t - t.dot(s.normal_ref) * s.normal_ref);
    }
    for (auto _ : state)
        for (std::size_t c = 0; c < kBatch; ++c)
        {
            BondResult res = ParallelBond::evaluate(bp, sw, in[c], old[c]);
            benchmark::DoNotOptimize(res);
        }
    state.SetItemsProcessed(static_cast<std::int64_t>(state.iterations() * kBatch));
    state.SetLabel(sw.rotate_with_pair ? "bonds, rotate_with_pair" : "bonds, fixed frame");
}
BENCHMARK(BM_ParallelBondKernel)->Arg(1)->Arg(0);

} // namespace
