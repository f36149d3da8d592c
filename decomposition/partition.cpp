#include "decomposition/partition.hpp"

#include <metis.h>

#include <algorithm>
#include <array>
#include <limits>
#include <numeric>
#include <stdexcept>
#include <string>

namespace stalkdem::decomposition
{

namespace
{

/// METIS sums weights in idx_t (32 bit in Debian 12's build); keep the totals below this with
/// a margin for METIS's internal sums of part weights and gains.
constexpr std::int64_t kMaxWeightSum = std::numeric_limits<idx_t>::max() / 4;

/// Copies weights into idx_t, dividing all by a common factor (rounding up, so that nonzero
/// weights stay nonzero) when their sum would overflow METIS's idx_t. Returns whether it had
/// to scale.
bool toIdx(const std::vector<std::int64_t>& in, std::vector<idx_t>& out)
{
    const std::int64_t total = std::accumulate(in.begin(), in.end(), std::int64_t{0});
    const std::int64_t factor = total > kMaxWeightSum ? total / kMaxWeightSum + 1 : 1;
    out.resize(in.size());
    std::transform(in.begin(), in.end(), out.begin(),
                   [factor](std::int64_t w)
                   { return static_cast<idx_t>((w + factor - 1) / factor); });
    return factor > 1;
}

} // namespace

std::vector<int> partitionCells(const CellGraph& graph, int parts, const PartitionOptions& options,
                                PartitionReport* report)
{
    PartitionReport local_report;
    PartitionReport& rep = report != nullptr ? *report : local_report;
    rep = PartitionReport{};
    const int n = graph.numVertices();
    if (parts < 1)
    {
        throw std::invalid_argument("partitionCells: parts must be >= 1, got " +
                                    std::to_string(parts));
    }
    if (parts > n)
    {
        throw InputError("domain decomposition: cannot cut " + std::to_string(n) + " cells into " +
                         std::to_string(parts) + " parts; use fewer ranks or a smaller cell size");
    }
    if (!(options.imbalance_tolerance > 1.0))
    {
        throw std::invalid_argument("partitionCells: imbalance_tolerance must be > 1");
    }
    if (parts == 1)
    {
        return std::vector<int>(static_cast<std::size_t>(n), 0);
    }

    std::vector<idx_t> xadj(graph.xadj().begin(), graph.xadj().end());
    std::vector<idx_t> adjncy(graph.adjncy().begin(), graph.adjncy().end());
    std::vector<idx_t> vwgt;
    std::vector<idx_t> adjwgt;
    const auto& weights = graph.vertexWeights();
    const bool no_work =
        std::all_of(weights.begin(), weights.end(), [](std::int64_t w) { return w == 0; });
    if (no_work)
    {
        /// An empty space: unit weights, i.e. a purely geometric cut.
        vwgt.assign(static_cast<std::size_t>(n), 1);
    }
    else
    {
        rep.weights_scaled = toIdx(weights, vwgt);
    }
    rep.weights_scaled = toIdx(graph.edgeWeights(), adjwgt) || rep.weights_scaled;

    idx_t nvtxs = n;
    idx_t ncon = 1;
    idx_t nparts = parts;
    real_t ubvec = static_cast<real_t>(options.imbalance_tolerance);
    std::vector<idx_t> part(static_cast<std::size_t>(n), 0);

    const auto run = [&](bool contiguous)
    {
        std::array<idx_t, METIS_NOPTIONS> opts{};
        METIS_SetDefaultOptions(opts.data());
        opts[METIS_OPTION_OBJTYPE] = METIS_OBJTYPE_CUT;
        opts[METIS_OPTION_NUMBERING] = 0;
        opts[METIS_OPTION_SEED] = options.seed;
        opts[METIS_OPTION_CONTIG] = contiguous ? 1 : 0;
        idx_t cut = 0;
        const int status = METIS_PartGraphKway(&nvtxs, &ncon, xadj.data(), adjncy.data(),
                                               vwgt.data(), nullptr, adjwgt.data(), &nparts,
                                               nullptr, &ubvec, opts.data(), &cut, part.data());
        rep.metis_edge_cut = cut;
        return status;
    };

    rep.called_metis = true;
    int status = METIS_ERROR;
    if (options.contiguous)
    {
        status = run(true);
        rep.contiguous = status == METIS_OK;
    }
    if (status != METIS_OK)
    {
        status = run(false);
    }
    if (status != METIS_OK)
    {
        throw std::runtime_error("partitionCells: METIS_PartGraphKway failed (status " +
                                 std::to_string(status) + ") for " + std::to_string(n) +
                                 " cells into " + std::to_string(parts) + " parts");
    }
    return std::vector<int>(part.begin(), part.end());
}

std::vector<std::int64_t> partWork(const CellGraph& graph, std::span<const int> part, int parts)
{
    if (part.size() != static_cast<std::size_t>(graph.numVertices()))
    {
        throw std::invalid_argument("partWork: one part per cell expected");
    }
    std::vector<std::int64_t> work(static_cast<std::size_t>(std::max(parts, 0)), 0);
    for (std::size_t c = 0; c < part.size(); ++c)
    {
        if (part[c] < 0 || part[c] >= parts)
        {
            throw std::invalid_argument("partWork: part " + std::to_string(part[c]) +
                                        " outside [0, " + std::to_string(parts) + ")");
        }
        work[static_cast<std::size_t>(part[c])] += graph.vertexWeights()[c];
    }
    return work;
}

double loadImbalance(std::span<const std::int64_t> part_work)
{
    if (part_work.empty())
    {
        return 1.0;
    }
    const std::int64_t total = std::accumulate(part_work.begin(), part_work.end(), std::int64_t{0});
    if (total == 0)
    {
        return 1.0;
    }
    const double mean = static_cast<double>(total) / static_cast<double>(part_work.size());
    return static_cast<double>(*std::max_element(part_work.begin(), part_work.end())) / mean;
}

std::int64_t edgeCut(const CellGraph& graph, std::span<const int> part)
{
    if (part.size() != static_cast<std::size_t>(graph.numVertices()))
    {
        throw std::invalid_argument("edgeCut: one part per cell expected");
    }
    std::int64_t cut = 0;
    for (int c = 0; c < graph.numVertices(); ++c)
    {
        const auto cu = static_cast<std::size_t>(c);
        for (std::int64_t e = graph.xadj()[cu]; e < graph.xadj()[cu + 1]; ++e)
        {
            const auto eu = static_cast<std::size_t>(e);
            const int d = graph.adjncy()[eu];
            /// Each undirected edge appears as (c, d) and (d, c): count it from the lower end.
            if (d > c && part[cu] != part[static_cast<std::size_t>(d)])
            {
                cut += graph.edgeWeights()[eu];
            }
        }
    }
    return cut;
}

} // namespace stalkdem::decomposition
