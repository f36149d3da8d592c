/// \file
/// Cost of one full neighbour-list build (cell grid, candidate pairs, sort, incidence rows in
/// partner-gid order) on the pile's dense FCC packing with the 1 mm skin (items = particles).

#include "bench_common.hpp"

#include "neighbor/neighbor_list.hpp"

#include <benchmark/benchmark.h>

namespace
{

using namespace stalkdem;

void BM_NeighborBuild(benchmark::State& state)
{
    const ParticleStore p = bench::fccPile(static_cast<int>(state.range(0)));
    NeighborList list;
    for (auto _ : state)
    {
        list.build(p, 1e-3);
        benchmark::DoNotOptimize(list.pairs().data());
    }
    state.SetItemsProcessed(static_cast<std::int64_t>(state.iterations() * p.size()));
    state.counters["particles"] = static_cast<double>(p.size());
    state.counters["pairs_per_particle"] =
        static_cast<double>(list.pairs().size()) / static_cast<double>(p.size());
}
// 4 * 8^3 = 2,048 and 4 * 17^3 = 19,652 spheres (the pile has 20,480)
BENCHMARK(BM_NeighborBuild)->Arg(8)->Arg(17)->Unit(benchmark::kMillisecond);

void BM_NeedsRebuild(benchmark::State& state)
{
    const ParticleStore p = bench::fccPile(17);
    NeighborList list;
    list.build(p, 1e-3);
    for (auto _ : state)
        benchmark::DoNotOptimize(list.needsRebuild(p));
    state.SetItemsProcessed(static_cast<std::int64_t>(state.iterations() * p.size()));
}
BENCHMARK(BM_NeedsRebuild);

} // namespace
