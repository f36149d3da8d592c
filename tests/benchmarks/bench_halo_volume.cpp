/// \file
/// Communication-volume estimate of the MPI decomposition (issue 4), without MPI: for a
/// particle layout and a rank count P it builds the cell graph, partitions it with METIS
/// (partitionCells, vertex weight = particles per cell), assigns owners and computes the ghost
/// export lists with Halo (HaloMethod::CellRegions, the production halo). From the lists it
/// reports per rank: ghosts, neighbour ranks, load imbalance, and the bytes sent per step and
/// per neighbour-list rebuild under the message sizes of issue 4's exchange.
///
/// Two kinds of layout:
///  - weak scaling: a block of spheres at the number density of a random dense pack, 20 000
///    particles per rank, the block doubling its shortest side each time P doubles;
///  - strong scaling: a crusher-like load, six 1700 mm stalks (cylinders filled with a lattice
///    of spheres), each cut into three segments that fit the 600 x 400 x 400 mm chamber, placed
///    at seeded random positions and orientations.
///
/// Run from the build directory (Release):  ./tests/benchmarks/stalkdem_halo_volume
/// Options: --max-ranks N (largest P, a power of two, default 128), --no-exact (skip the exact
/// ParticlePairs halo of the crusher layout, printed for comparison), --quick (spheres of
/// r = 1 mm only, skipping the tables for the paper's r = 2 mm). Prints Markdown tables on
/// stdout and the time of each case on stderr.

#include "decomposition/cell_graph.hpp"
#include "decomposition/halo.hpp"
#include "decomposition/ownership.hpp"
#include "decomposition/partition.hpp"

#include <Eigen/Geometry>

#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <numbers>
#include <numeric>
#include <random>
#include <string>
#include <string_view>
#include <vector>

namespace
{

using namespace stalkdem;
using namespace stalkdem::decomposition;

/// Message sizes of issue 4's exchange (the lead's figures, not measured here): each step a
/// ghost receives position, velocity and angular velocity (9 doubles); at each neighbour
/// rebuild every ghost is resent with all its fields (~20 fields) and every particle that
/// changes owner migrates with its contact and bond histories.
constexpr double kBytesPerGhostStep = 72.0;
constexpr double kBytesPerGhostRebuild = 200.0;
constexpr double kBytesPerMigrant = 300.0;

/// A simple latency-bandwidth model of one step's ghost exchange (assumptions, not
/// measurements): a point-to-point message costs kLatency plus its bytes over kBandwidth, as
/// for a current InfiniBand or a shared-memory transport; messages are not overlapped.
constexpr double kLatency = 2e-6;  // s per message
constexpr double kBandwidth = 5e9; // bytes/s per rank

constexpr double kMm = 1e-3;

/// Particle positions and the box the cell grid covers.
struct Layout
{
    std::vector<Vec3> positions;
    std::vector<GlobalId> gids;
    Vec3 lo = Vec3::Zero();
    Vec3 hi = Vec3::Zero();
};

/// A uniform double in [0, 1) from the raw 64-bit engine output: the C++ standard fixes
/// mt19937_64's sequence but not uniform_real_distribution's algorithm, so this keeps the
/// layouts (and the printed numbers) identical with every standard library.
double unit(std::mt19937_64& rng)
{
    return static_cast<double>(rng() >> 11) * 0x1.0p-53;
}

void numberParticles(Layout& layout)
{
    layout.gids.resize(layout.positions.size());
    std::iota(layout.gids.begin(), layout.gids.end(), GlobalId{1});
}

/// Packing fraction of a random dense pack of equal spheres (random close packing, about 0.64:
/// Scott & Kilgour, J. Phys. D 2 (1969) 863).
constexpr double kRandomDensePacking = 0.64;

/// The weak-scaling block for `ranks` (a power of two) ranks: 25 x 25 x 32 = 20 000 particles
/// per rank; each doubling of the rank count doubles the block's shortest side (ties: the
/// lower axis), so the block stays within a factor 2 of a cube and holds exactly
/// 20 000 * ranks particles. The particles form a random pack at the number density of a
/// random dense pack of spheres of this radius: the block is cut into cubes of edge
/// a = (pi/6 / 0.64)^(1/3) * 2 r (one sphere volume per 0.64 a^3) and each centre is uniform
/// in its own cube. A lattice would put its planes at fixed distances from the cell faces, so
/// the counts within a distance of a face (ghosts, migrants) would alias; the stratified
/// random pack has the same mean density without that (its spheres may overlap: the counts
/// depend on the centres only).
Layout weakBlock(int ranks, double radius)
{
    std::array<int, 3> n{25, 25, 32};
    for (int p = 1; p < ranks; p *= 2)
    {
        const auto shortest = std::min_element(n.begin(), n.end());
        *shortest *= 2;
    }
    Layout layout;
    layout.positions.reserve(static_cast<std::size_t>(n[0]) * static_cast<std::size_t>(n[1]) *
                             static_cast<std::size_t>(n[2]));
    const double spacing = std::cbrt(std::numbers::pi / 6.0 / kRandomDensePacking) * 2.0 * radius;
    std::mt19937_64 rng(20261214);
    for (int k = 0; k < n[2]; ++k)
        for (int j = 0; j < n[1]; ++j)
            for (int i = 0; i < n[0]; ++i)
            {
                const double x = (i + unit(rng)) * spacing;
                const double y = (j + unit(rng)) * spacing;
                const double z = (k + unit(rng)) * spacing;
                layout.positions.emplace_back(x, y, z);
            }
    layout.hi = Vec3(n[0] * spacing, n[1] * spacing, n[2] * spacing);
    numberParticles(layout);
    return layout;
}

/// Squared distance between the segments [p0, p1] and [q0, q1] (closest points by clamped
/// parameters, e.g. Ericson, Real-Time Collision Detection, 2005, section 5.1.9).
double segmentDistance2(const Vec3& p0, const Vec3& p1, const Vec3& q0, const Vec3& q1)
{
    const Vec3 d1 = p1 - p0;
    const Vec3 d2 = q1 - q0;
    const Vec3 r = p0 - q0;
    const double a = d1.squaredNorm();
    const double e = d2.squaredNorm();
    const double f = d2.dot(r);
    const double c = d1.dot(r);
    const double b = d1.dot(d2);
    const double denom = a * e - b * b;
    double s = denom > 0.0 ? std::clamp((b * f - c * e) / denom, 0.0, 1.0) : 0.0;
    double t = (b * s + f) / e;
    if (t < 0.0)
    {
        t = 0.0;
        s = std::clamp(-c / a, 0.0, 1.0);
    }
    else if (t > 1.0)
    {
        t = 1.0;
        s = std::clamp((b - c) / a, 0.0, 1.0);
    }
    return ((p0 + s * d1) - (q0 + t * d2)).squaredNorm();
}

struct CrusherSpec
{
    Vec3 chamber{600 * kMm, 400 * kMm, 400 * kMm};
    int stalks = 6;
    double stalk_length = 1700 * kMm;
    /// Within the paper's measured lower-stalk cross-sections (ellipses of 19.5 x 23.1 mm and
    /// 17.7 x 21.2 mm); 22 mm gives 74 712 spheres of 2 mm diameter per stalk (85 000 would
    /// need about 23.5 mm).
    double stalk_diameter = 22 * kMm;
    /// The shortest piece count that fits: 1700 / 3 = 567 mm < 600 mm (a whole stalk does
    /// not fit, the chamber's diagonal is 825 mm).
    int segments_per_stalk = 3;
};

/// The crusher-like load: every stalk segment is a cylinder filled with a simple cubic
/// lattice (spacing = sphere diameter) in its own frame, centres within the cylinder's radius.
/// Segments are placed one by one at seeded random centres and directions, kept if the whole
/// cylinder lies in the chamber and its axis stays a diameter plus one spacing away from every
/// segment already placed (no overlap).
Layout crusherLoad(const CrusherSpec& spec, double spacing)
{
    std::mt19937_64 rng(1600);
    const double length = spec.stalk_length / spec.segments_per_stalk;
    const double radius = 0.5 * spec.stalk_diameter;
    const double clearance = spec.stalk_diameter + spacing;
    std::vector<std::array<Vec3, 2>> axes;
    const int segments = spec.stalks * spec.segments_per_stalk;
    Layout layout;
    layout.hi = spec.chamber;
    for (int tries = 0; static_cast<int>(axes.size()) < segments; ++tries)
    {
        if (tries > 10'000'000)
        {
            std::fprintf(stderr, "crusherLoad: could not place %d segments\n", segments);
            std::exit(1);
        }
        const Vec3 centre(unit(rng) * spec.chamber.x(), unit(rng) * spec.chamber.y(),
                          unit(rng) * spec.chamber.z());
        /// Uniform direction on the sphere (Archimedes: z uniform in [-1, 1]).
        const double cz = 2.0 * unit(rng) - 1.0;
        const double phi = 2.0 * std::numbers::pi * unit(rng);
        const double sz = std::sqrt(1.0 - cz * cz);
        const Vec3 axis(sz * std::cos(phi), sz * std::sin(phi), cz);
        const Vec3 a = centre - 0.5 * length * axis;
        const Vec3 b = centre + 0.5 * length * axis;
        /// The cylinder lies in the box iff both end disks do: per axis an end disk reaches
        /// radius * sqrt(1 - axis_d^2) beyond its centre.
        bool inside = true;
        for (int d = 0; d < 3; ++d)
        {
            const double spread = radius * std::sqrt(std::max(0.0, 1.0 - axis[d] * axis[d]));
            for (const Vec3& end : {a, b})
                inside = inside && end[d] - spread >= 0.0 && end[d] + spread <= spec.chamber[d];
        }
        if (!inside)
            continue;
        const bool clear = std::all_of(
            axes.begin(), axes.end(),
            [&](const std::array<Vec3, 2>& other)
            { return segmentDistance2(a, b, other[0], other[1]) >= clearance * clearance; });
        if (!clear)
            continue;
        axes.push_back({a, b});
    }
    for (const auto& [a, b] : axes)
    {
        const Vec3 axis = (b - a).normalized();
        const Vec3 u = axis.unitOrthogonal();
        const Vec3 v = axis.cross(u);
        const int slices = static_cast<int>(std::floor(length / spacing));
        const int across = static_cast<int>(std::ceil(spec.stalk_diameter / spacing)) + 1;
        for (int s = 0; s < slices; ++s)
            for (int j = 0; j < across; ++j)
                for (int i = 0; i < across; ++i)
                {
                    const double y = (i - 0.5 * (across - 1)) * spacing;
                    const double z = (j - 0.5 * (across - 1)) * spacing;
                    if (y * y + z * z > radius * radius)
                        continue;
                    layout.positions.push_back(a + ((s + 0.5) * spacing) * axis + y * u + z * v);
                }
    }
    numberParticles(layout);
    return layout;
}

/// One row of a table: the decomposition of one layout on `ranks` ranks.
struct Row
{
    int ranks = 1;
    std::size_t particles = 0;
    int cells = 0;
    double imbalance = 1.0;
    std::size_t owned_max = 0;
    std::size_t ghosts_max = 0;
    double ghosts_mean = 0.0;
    double ghost_ratio_max = 0.0; // max over ranks of ghosts / owned
    std::size_t neighbours_max = 0;
    double neighbours_mean = 0.0;
    double step_bytes_max = 0.0;
    double step_bytes_mean = 0.0;
    double rebuild_bytes_max = 0.0;
    double rebuild_bytes_mean = 0.0;
    std::size_t migrants_max = 0;
    double model_step_seconds_max = 0.0;
    bool has_exact = false;
    std::size_t exact_ghosts_max = 0;
    double exact_ghosts_mean = 0.0;
    std::size_t exact_neighbours_max = 0;
    double seconds = 0.0;
};

struct RankCounts
{
    std::vector<std::size_t> sent;
    std::vector<std::size_t> received;
    std::vector<std::size_t> messages;
    std::vector<std::vector<int>> partners;
};

RankCounts countLinks(const RankPairLists& lists, int ranks)
{
    RankCounts c;
    const auto p = static_cast<std::size_t>(ranks);
    c.sent.assign(p, 0);
    c.received.assign(p, 0);
    c.messages.assign(p, 0);
    c.partners.assign(p, {});
    for (const auto& link : lists.links())
    {
        const std::size_t count = link.end - link.begin;
        const auto from = static_cast<std::size_t>(link.from);
        const auto to = static_cast<std::size_t>(link.to);
        c.sent[from] += count;
        c.received[to] += count;
        ++c.messages[from];
        ++c.messages[to];
        c.partners[from].push_back(link.to);
        c.partners[to].push_back(link.from);
    }
    for (auto& partners : c.partners)
    {
        std::sort(partners.begin(), partners.end());
        partners.erase(std::unique(partners.begin(), partners.end()), partners.end());
    }
    return c;
}

Row evaluate(const Layout& layout, double range, double min_cell_size, double skin, int ranks,
             bool exact, const PartitionOptions& options = {})
{
    const auto start = std::chrono::steady_clock::now();
    const CellGrid grid(layout.lo, layout.hi, range, min_cell_size);
    const CellGraph graph = makeCellGraph(grid, layout.positions);
    const std::vector<int> part = partitionCells(graph, ranks, options);
    const std::vector<std::int64_t> work = partWork(graph, part, ranks);
    const Ownership ownership(grid, part, ranks, layout.positions, layout.gids);
    const Halo halo(grid, part, ownership, layout.positions);

    /// Migration bound: between two rebuilds no particle moves more than skin / 2 (the
    /// rebuild rule), so only particles within skin / 2 of a cell owned by another rank can
    /// change owner at the next rebuild. The same region test with reach skin / 2 lists them
    /// (a particle near an edge is listed for several ranks but migrates to one: count it once).
    const std::size_t n = layout.positions.size();
    const std::vector<double> drift(n, 0.5 * skin);
    const Halo near_boundary(grid, part, ownership, layout.positions, drift);

    Row row;
    row.ranks = ranks;
    row.particles = n;
    row.cells = grid.numCells();
    row.imbalance = loadImbalance(work);

    const RankCounts counts = countLinks(halo.lists(), ranks);
    std::vector<std::size_t> migrants(static_cast<std::size_t>(ranks), 0);
    {
        std::vector<char> counted(n, 0);
        for (const auto& link : near_boundary.lists().links())
        {
            for (const std::size_t index : near_boundary.exportIndices(link.from, link.to))
            {
                if (counted[index] == 0)
                {
                    counted[index] = 1;
                    ++migrants[static_cast<std::size_t>(link.from)];
                }
            }
        }
    }
    double neighbours_sum = 0.0;
    double step_sum = 0.0;
    double rebuild_sum = 0.0;
    for (int r = 0; r < ranks; ++r)
    {
        const auto q = static_cast<std::size_t>(r);
        const std::size_t owned = ownership.numOwned(r);
        const std::size_t ghosts = counts.received[q];
        row.owned_max = std::max(row.owned_max, owned);
        row.ghosts_max = std::max(row.ghosts_max, ghosts);
        if (owned > 0)
        {
            row.ghost_ratio_max = std::max(row.ghost_ratio_max, static_cast<double>(ghosts) /
                                                                    static_cast<double>(owned));
        }
        row.neighbours_max = std::max(row.neighbours_max, counts.partners[q].size());
        neighbours_sum += static_cast<double>(counts.partners[q].size());
        const double step_bytes = kBytesPerGhostStep * static_cast<double>(counts.sent[q]);
        const double rebuild_bytes = kBytesPerGhostRebuild * static_cast<double>(counts.sent[q]) +
                                     kBytesPerMigrant * static_cast<double>(migrants[q]);
        row.step_bytes_max = std::max(row.step_bytes_max, step_bytes);
        row.rebuild_bytes_max = std::max(row.rebuild_bytes_max, rebuild_bytes);
        step_sum += step_bytes;
        rebuild_sum += rebuild_bytes;
        row.migrants_max = std::max(row.migrants_max, migrants[q]);
        const double model = kLatency * static_cast<double>(counts.messages[q]) +
                             kBytesPerGhostStep *
                                 static_cast<double>(counts.sent[q] + counts.received[q]) /
                                 kBandwidth;
        row.model_step_seconds_max = std::max(row.model_step_seconds_max, model);
    }
    row.ghosts_mean = static_cast<double>(halo.totalGhosts()) / ranks;
    row.neighbours_mean = neighbours_sum / ranks;
    row.step_bytes_mean = step_sum / ranks;
    row.rebuild_bytes_mean = rebuild_sum / ranks;

    if (exact)
    {
        const Halo pairs(grid, part, ownership, layout.positions, {}, HaloMethod::ParticlePairs);
        row.has_exact = true;
        row.exact_ghosts_mean = static_cast<double>(pairs.totalGhosts()) / ranks;
        const RankCounts exact_counts = countLinks(pairs.lists(), ranks);
        for (int r = 0; r < ranks; ++r)
        {
            const auto q = static_cast<std::size_t>(r);
            row.exact_ghosts_max = std::max(row.exact_ghosts_max, exact_counts.received[q]);
            row.exact_neighbours_max =
                std::max(row.exact_neighbours_max, exact_counts.partners[q].size());
        }
    }
    row.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    return row;
}

/// Bytes in SI units (1 kB = 1000 B), three significant digits.
std::string bytes(double b)
{
    char buf[32];
    if (b >= 1e6)
        std::snprintf(buf, sizeof buf, "%.3g MB", b / 1e6);
    else if (b >= 1e3)
        std::snprintf(buf, sizeof buf, "%.3g kB", b / 1e3);
    else
        std::snprintf(buf, sizeof buf, "%.0f B", b);
    return buf;
}

void printTable(const std::vector<Row>& rows)
{
    const bool exact = !rows.empty() && rows.back().has_exact;
    std::printf("| P | particles | cells | imbalance | owned max | ghosts mean | ghosts max | "
                "ghosts/owned mean | ghosts/owned max | nbr ranks mean | nbr ranks max | "
                "sent/step mean | sent/step max | sent/rebuild mean | sent/rebuild max | "
                "migrants max (bound) | model comm/step max |%s\n",
                exact ? " exact ghosts mean | exact ghosts max | exact nbr ranks max |" : "");
    std::printf("|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|%s\n",
                exact ? "---|---|---|" : "");
    for (const Row& r : rows)
    {
        const double owned_mean = static_cast<double>(r.particles) / r.ranks;
        std::printf("| %d | %zu | %d | %.3f | %zu | %.0f | %zu | %.3f | %.3f | %.1f | %zu | %s | "
                    "%s | %s | %s | %zu | %.0f us |",
                    r.ranks, r.particles, r.cells, r.imbalance, r.owned_max, r.ghosts_mean,
                    r.ghosts_max, r.ghosts_mean / owned_mean, r.ghost_ratio_max, r.neighbours_mean,
                    r.neighbours_max, bytes(r.step_bytes_mean).c_str(),
                    bytes(r.step_bytes_max).c_str(), bytes(r.rebuild_bytes_mean).c_str(),
                    bytes(r.rebuild_bytes_max).c_str(), r.migrants_max,
                    r.model_step_seconds_max * 1e6);
        if (r.has_exact)
            std::printf(" %.0f | %zu | %zu |", r.exact_ghosts_mean, r.exact_ghosts_max,
                        r.exact_neighbours_max);
        std::printf("\n");
    }
    double total = 0.0;
    for (const Row& r : rows)
        total += r.seconds;
    std::printf("\n(%.1f s for this table)\n\n", total);
}

struct Options
{
    int max_ranks = 128;
    bool exact = true;
    bool quick = false;
};

Options parse(int argc, char** argv)
{
    Options o;
    for (int i = 1; i < argc; ++i)
    {
        const std::string_view arg = argv[i];
        if (arg == "--max-ranks" && i + 1 < argc)
            o.max_ranks = std::atoi(argv[++i]);
        else if (arg == "--no-exact")
            o.exact = false;
        else if (arg == "--quick")
            o.quick = true;
        else
        {
            std::fprintf(stderr,
                         "usage: %s [--max-ranks N (power of two)] [--no-exact] [--quick]\n",
                         argv[0]);
            std::exit(2);
        }
    }
    if (o.max_ranks < 1 || (o.max_ranks & (o.max_ranks - 1)) != 0)
    {
        std::fprintf(stderr, "--max-ranks must be a power of two >= 1\n");
        std::exit(2);
    }
    return o;
}

/// One weak-scaling table: a new block per rank count.
void weakTable(const Options& o, double radius, double range, double min_cell_size, double skin)
{
    std::printf("### Weak scaling: block of spheres r = %.3g mm at random dense packing "
                "(fraction %.2f), 20 000 per rank; interaction range %.3g mm (incl. skin "
                "%.3g mm), cell edge %.3g mm\n\n",
                radius / kMm, kRandomDensePacking, range / kMm, skin / kMm,
                std::max(range, min_cell_size) / kMm);
    std::vector<Row> rows;
    for (int p = 1; p <= o.max_ranks; p *= 2)
    {
        const Layout layout = weakBlock(p, radius);
        rows.push_back(evaluate(layout, range, min_cell_size, skin, p, false));
        std::fprintf(stderr, "weak r=%g range=%g P=%d: %.1f s\n", radius / kMm, range / kMm, p,
                     rows.back().seconds);
    }
    printTable(rows);
}

/// One strong-scaling table of the crusher load. contiguous: PartitionOptions::contiguous
/// (partitionCells' default true). In this sparse load (about 10 % of the cells hold particles)
/// a contiguous part must connect its pieces of stalk through empty cells, which METIS does
/// by handing some parts large empty regions that touch many stalks of other ranks: the
/// table without contiguity shows what that costs.
void crusherTable(const Options& o, double radius, double range, double skin, bool contiguous,
                  bool exact)
{
    const CrusherSpec spec;
    const Layout layout = crusherLoad(spec, 2.0 * radius);
    int occupied = 0;
    const CellGrid grid(layout.lo, layout.hi, range);
    {
        std::vector<char> full(static_cast<std::size_t>(grid.numCells()), 0);
        for (const Vec3& x : layout.positions)
            full[static_cast<std::size_t>(grid.cellOf(x))] = 1;
        occupied = static_cast<int>(std::count(full.begin(), full.end(), 1));
    }
    std::printf("### Strong scaling: crusher-like load, %d stalks of %.0f mm x %.0f mm in %d "
                "segments each, spheres r = %.3g mm on a simple cubic lattice (%zu particles, "
                "%.0f per stalk), chamber %.0f x %.0f x %.0f mm; interaction range %.3g mm "
                "(incl. skin %.3g mm), %d of %d cells occupied; %s parts\n\n",
                spec.stalks, spec.stalk_length / kMm, spec.stalk_diameter / kMm,
                spec.segments_per_stalk, radius / kMm, layout.positions.size(),
                static_cast<double>(layout.positions.size()) / spec.stalks, spec.chamber.x() / kMm,
                spec.chamber.y() / kMm, spec.chamber.z() / kMm, range / kMm, skin / kMm, occupied,
                grid.numCells(), contiguous ? "contiguous (default)" : "non-contiguous");
    PartitionOptions options;
    options.contiguous = contiguous;
    std::vector<Row> rows;
    for (int p = 1; p <= o.max_ranks; p *= 2)
    {
        rows.push_back(evaluate(layout, range, 0.0, skin, p, exact && o.exact, options));
        std::fprintf(stderr, "crusher r=%g contiguous=%d P=%d: %.1f s\n", radius / kMm,
                     contiguous ? 1 : 0, p, rows.back().seconds);
    }
    printTable(rows);
}

} // namespace

int main(int argc, char** argv)
{
    const Options o = parse(argc, argv);
    const double skin = 0.4 * kMm;
    /// Bonded range: the paper's contact radius after bonding is 6 mm per particle (Zhang et
    /// al. 2020, section "Calibration of bonding parameters"), so a bond lives until the
    /// centres are 6 + 6 mm apart; plus the Verlet skin.
    const double bonded_range = 12.0 * kMm + skin;
    std::printf("# Halo communication volume (stalkdem_halo_volume)\n\n"
                "Bytes per rank (SI, 1 kB = 1000 B): per step %.0f B per ghost sent; per rebuild "
                "%.0f B per ghost sent plus %.0f B per migrating particle (bound: particles "
                "within skin/2 of another rank's cells). Model comm/step: %.0f us per message "
                "+ bytes sent and received at %.0f GB/s, the slowest rank. 'cells' counts the "
                "cell graph's vertices; 'nbr ranks': ranks a rank sends to or receives from.\n\n",
                kBytesPerGhostStep, kBytesPerGhostRebuild, kBytesPerMigrant, kLatency * 1e6,
                kBandwidth / 1e9);
    /// Spheres of 2 mm diameter (the brief of issue 4). Unbonded range = 2 r + skin; there the
    /// cells are coarsened to 3 ranges (7.2 mm for r = 1 mm) so that METIS gets ~60 000 cells
    /// at P = 128 instead of 1.5 million: the halo's reach stays the range, only the
    /// granularity of the part boundaries changes.
    const auto unbonded = [&](double radius) { return 2.0 * radius + skin; };
    weakTable(o, 1.0 * kMm, bonded_range, 0.0, skin);
    weakTable(o, 1.0 * kMm, unbonded(1.0 * kMm), 3.0 * unbonded(1.0 * kMm), skin);
    if (!o.quick)
    {
        /// The paper's spheres: "particles in the same radius of 2 mm" (Zhang et al. 2020).
        weakTable(o, 2.0 * kMm, bonded_range, 0.0, skin);
        weakTable(o, 2.0 * kMm, unbonded(2.0 * kMm), 3.0 * unbonded(2.0 * kMm), skin);
    }
    crusherTable(o, 1.0 * kMm, bonded_range, skin, true, true);
    crusherTable(o, 1.0 * kMm, bonded_range, skin, false, true);
    if (!o.quick)
        crusherTable(o, 2.0 * kMm, bonded_range, skin, true, true);
    return 0;
}
