/// \file
/// Whole time steps of a small settling pile (the pile benchmark's material, walls and dt,
/// at 2,048 and 19,652 spheres): items = particle-steps, the figure runs/bench reports.

#include "bench_common.hpp"

#include "physics/materials.hpp"
#include "sim/simulation.hpp"

#include <benchmark/benchmark.h>

namespace
{

using namespace stalkdem;

Setup pileSetup(int cells)
{
    Setup s;
    s.particles = bench::fccPile(cells);
    s.materials.push_back({"grain", 1e7, 0.3, 250.0});
    s.material_names.push_back("grain");
    s.interactions = PairTable<Interaction>(1);
    s.interactions.set(0, 0, Interaction{0.5, 0.5, 0.0});
    const double r = 0.002, edge = std::sqrt(2.0) * r * (2 * cells - 1) + 2.0 * r;
    auto wall = [&](const Vec3& point, const Vec3& normal)
    {
        PlaneWall w;
        w.point = point;
        w.normal = normal;
        w.material = 0;
        w.youngs_modulus = 1e7;
        w.poisson_ratio = 0.3;
        s.walls.push_back(w);
    };
    wall(Vec3::Zero(), Vec3::UnitZ());
    wall(Vec3::Zero(), Vec3::UnitX());
    wall(Vec3(edge, 0, 0), -Vec3::UnitX());
    wall(Vec3::Zero(), Vec3::UnitY());
    wall(Vec3(0, edge, 0), -Vec3::UnitY());
    s.gravity = Vec3(0, 0, -9.81);
    s.dt = 1e-6;
    s.skin = 1e-3;
    return s;
}

void BM_PileStep(benchmark::State& state)
{
    Simulation sim(pileSetup(static_cast<int>(state.range(0))));
    for (int s = 0; s < 200; ++s) // let the contacts close before timing
        sim.step();
    for (auto _ : state)
        sim.step();
    state.SetItemsProcessed(
        static_cast<std::int64_t>(state.iterations() * sim.particles().n_owned));
    state.counters["contacts_per_particle"] =
        static_cast<double>(sim.activeContacts()) / static_cast<double>(sim.particles().n_owned);
}
BENCHMARK(BM_PileStep)->Arg(8)->Arg(17)->Unit(benchmark::kMillisecond);

} // namespace
