#include "decomposition/mpi_domain.hpp"

#include "decomposition/exact_reduce.hpp"
#include "decomposition/halo.hpp"
#include "decomposition/ownership.hpp"
#include "decomposition/partition.hpp"
#include "sim/state_codec.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <chrono>
#include <climits>
#include <cmath>
#include <numeric>
#include <stdexcept>

namespace stalkdem::decomposition
{

namespace
{

using Clock = std::chrono::steady_clock;

double secondsSince(Clock::time_point t0)
{
    return std::chrono::duration<double>(Clock::now() - t0).count();
}

int checkedInt(std::size_t n, const char* what)
{
    if (n > static_cast<std::size_t>(INT_MAX))
        throw std::runtime_error(fmt::format("{}: {} bytes exceed one MPI message", what, n));
    return static_cast<int>(n);
}

/// Packed messages for the other ranks in one buffer: message d is bytes[displ[d], +count[d]).
struct Messages
{
    codec::Bytes bytes;
    std::vector<int> count, displ;
    std::span<const std::byte> of(int rank) const
    {
        return {bytes.data() + displ[rank], static_cast<std::size_t>(count[rank])};
    }
};

/// Packs part[d] for every rank d but this one (whose part stays as it is).
template <class Pack> Messages packFor(int size, int self, const Pack& pack)
{
    Messages m;
    m.count.assign(size, 0);
    m.displ.assign(size, 0);
    for (int d = 0; d < size; ++d)
    {
        m.displ[d] = checkedInt(m.bytes.size(), "migration");
        if (d != self)
            pack(d, m.bytes);
        m.count[d] = checkedInt(m.bytes.size() - static_cast<std::size_t>(m.displ[d]), "migration");
    }
    return m;
}

/// Sends message d to rank d; returns the messages every rank sent here, by source.
Messages exchange(MPI_Comm comm, const Messages& out, std::uint64_t& sent)
{
    const int size = static_cast<int>(out.count.size());
    Messages in;
    in.count.assign(size, 0);
    in.displ.assign(size, 0);
    MPI_Alltoall(out.count.data(), 1, MPI_INT, in.count.data(), 1, MPI_INT, comm);
    std::size_t total = 0;
    for (int s = 0; s < size; ++s)
    {
        in.displ[s] = checkedInt(total, "migration");
        total += static_cast<std::size_t>(in.count[s]);
    }
    in.bytes.resize(total);
    MPI_Alltoallv(out.bytes.data(), out.count.data(), out.displ.data(), MPI_BYTE, in.bytes.data(),
                  in.count.data(), in.displ.data(), MPI_BYTE, comm);
    sent += out.bytes.size();
    return in;
}

/// Parts renumbered so that as much work as possible keeps its rank: METIS numbers its parts
/// arbitrarily, and a relabelled partition moves only the particles that must move.
std::vector<int> relabel(const std::vector<int>& fresh, const std::vector<int>& old,
                         const std::vector<std::int64_t>& weight, int parts)
{
    if (old.size() != fresh.size())
        return fresh;
    std::vector<std::int64_t> overlap(static_cast<std::size_t>(parts) * parts, 0);
    for (std::size_t c = 0; c < fresh.size(); ++c)
        overlap[static_cast<std::size_t>(fresh[c]) * parts + old[c]] += weight[c] + 1;
    std::vector<std::size_t> order(overlap.size());
    std::iota(order.begin(), order.end(), 0);
    std::stable_sort(order.begin(), order.end(),
                     [&](std::size_t x, std::size_t y) { return overlap[x] > overlap[y]; });
    std::vector<int> to(parts, -1), taken(parts, 0);
    for (std::size_t o : order)
    {
        const int f = static_cast<int>(o / parts), r = static_cast<int>(o % parts);
        if (to[f] < 0 && !taken[r])
        {
            to[f] = r;
            taken[r] = 1;
        }
    }
    std::vector<int> out(fresh.size());
    for (std::size_t c = 0; c < fresh.size(); ++c)
        out[c] = to[fresh[c]];
    return out;
}

} // namespace

MpiDomain::MpiDomain(MPI_Comm comm, MpiDomainOptions options)
    : _comm(comm), _exact(comm), _opt(options)
{
    MPI_Comm_rank(_comm, &_rank);
    MPI_Comm_size(_comm, &_size);
}

bool MpiDomain::any(bool local)
{
    int flag = local ? 1 : 0;
    MPI_Allreduce(MPI_IN_PLACE, &flag, 1, MPI_INT, MPI_MAX, _comm);
    return flag != 0;
}

void MpiDomain::sum(std::span<ExactSum> values)
{
    const auto t0 = Clock::now();
    _exact.reduce(values);
    _comm_seconds += secondsSince(t0);
}

double MpiDomain::imbalance(std::span<const std::int64_t> work)
{
    std::int64_t mine = std::accumulate(work.begin(), work.end(), std::int64_t{0});
    std::int64_t total = 0, most = 0;
    MPI_Allreduce(&mine, &total, 1, MPI_INT64_T, MPI_SUM, _comm);
    MPI_Allreduce(&mine, &most, 1, MPI_INT64_T, MPI_MAX, _comm);
    return total > 0 ? double(most) * _size / double(total) : 1.0;
}

void MpiDomain::repartition(const SimulationState& mine, std::span<const std::int64_t> work)
{
    // Rank 0 gathers every position and work (only at a repartition) and builds the graph:
    // vertex weights = work per cell, edge weights = particles near each shared boundary.
    const int n = checkedInt(mine.particles.size(), "repartition");
    std::vector<int> counts(_size), displ(_size);
    MPI_Gather(&n, 1, MPI_INT, counts.data(), 1, MPI_INT, 0, _comm);
    std::size_t total = 0;
    for (int r = 0; r < _size && _rank == 0; ++r)
    {
        displ[r] = checkedInt(total, "repartition");
        total += static_cast<std::size_t>(counts[r]);
    }
    std::vector<Vec3> x(_rank == 0 ? total : 0);
    std::vector<std::int64_t> w(_rank == 0 ? total : 0);
    std::vector<int> counts3(_size), displ3(_size);
    for (int r = 0; r < _size; ++r)
    {
        counts3[r] = 3 * counts[r];
        displ3[r] = 3 * displ[r];
    }
    MPI_Gatherv(mine.particles.position.data(), 3 * n, MPI_DOUBLE, x.data(), counts3.data(),
                displ3.data(), MPI_DOUBLE, 0, _comm);
    MPI_Gatherv(work.data(), n, MPI_INT64_T, w.data(), counts.data(), displ.data(), MPI_INT64_T, 0,
                _comm);
    std::vector<int> part(static_cast<std::size_t>(_grid->numCells()));
    if (_rank == 0)
    {
        const CellGraph graph = makeCellGraph(*_grid, x, w);
        PartitionOptions opt;
        // Not contiguous: a stalk crossing a mostly empty chamber would otherwise be joined
        // into parts through empty cells, and such parts have long boundaries (in the
        // crusher layout of stalkdem_halo_volume, 5x the ghosts of the worst rank).
        opt.contiguous = false;
        // 1 % (METIS's default allows 3 %, partitionCells' 5 %): with cells of a few particles
        // each, METIS reaches it, and every per cent is lost parallel efficiency.
        opt.imbalance_tolerance = 1.01;
        std::vector<int> fresh = partitionCells(graph, _size, opt);
        part = relabel(fresh, _part, graph.vertexWeights(), _size);
        _predicted_imbalance = loadImbalance(partWork(graph, part, _size));
    }
    MPI_Bcast(part.data(), checkedInt(part.size(), "repartition"), MPI_INT, 0, _comm);
    MPI_Bcast(&_predicted_imbalance, 1, MPI_DOUBLE, 0, _comm);
    _part = std::move(part);
}

Distribution MpiDomain::distribute(SimulationState mine, std::span<const std::int64_t> work,
                                   const DomainSpec& domain, std::int64_t step)
{
    const auto t0 = Clock::now();
    const double before = imbalance(work);
    bool rebalanced = false;
    if (!_grid)
    {
        const Vec3 extent = domain.hi - domain.lo;
        const double volume = std::max(extent.prod(), 0.0);
        const double coarse = std::cbrt(volume / MpiDomainOptions::kMaxCells);
        _grid.emplace(domain.lo, domain.hi, domain.interaction_range,
                      std::max(_opt.min_cell_size, coarse));
        repartition(mine, work);
        _last_repartition = step;
        rebalanced = true;
    }
    else if (_rebalance_requested ||
             (before > _opt.rebalance_threshold &&
              step - _last_repartition >= _opt.rebalance_interval && paidBack()))
    {
        repartition(mine, work);
        _last_repartition = step;
        rebalanced = true;
    }
    _rebalance_requested = false;

    // Destination of each particle held here, looked up by gid.
    const ParticleStore& p = mine.particles;
    std::vector<std::pair<GlobalId, int>> dest(p.size());
    for (std::size_t k = 0; k < p.size(); ++k)
        dest[k] = {p.gid[k], _part[_grid->cellOf(p.position[k])]};
    std::vector<std::pair<GlobalId, int>> dest_by_gid = dest;
    std::sort(dest_by_gid.begin(), dest_by_gid.end());
    const auto destOf = [&](GlobalId id) -> int
    {
        const auto it = std::lower_bound(dest_by_gid.begin(), dest_by_gid.end(),
                                         std::pair<GlobalId, int>{id, INT_MIN});
        return it != dest_by_gid.end() && it->first == id ? it->second : -1;
    };
    std::size_t moved = 0;
    std::vector<SimulationState> frag(_size);
    std::vector<std::vector<std::size_t>> rows(_size);
    for (std::size_t k = 0; k < p.size(); ++k)
    {
        rows[dest[k].second].push_back(k);
        moved += dest[k].second != _rank;
    }
    for (int d = 0; d < _size; ++d)
        codec::appendParticles(frag[d].particles, p, rows[d]);
    // A bond or spring goes to the new owner of each of its particles held here.
    const auto twoWays = [&](GlobalId a, GlobalId b, auto&& send)
    {
        const int da = destOf(a), db = destOf(b);
        if (da >= 0)
            send(da);
        if (db >= 0 && db != da)
            send(db);
    };
    std::vector<std::vector<std::size_t>> bond_rows(_size);
    for (std::size_t k = 0; k < mine.bonds.size(); ++k)
        twoWays(mine.bonds.gid_a[k], mine.bonds.gid_b[k],
                [&](int d) { bond_rows[d].push_back(k); });
    for (int d = 0; d < _size; ++d)
        codec::appendBonds(frag[d].bonds, mine.bonds, bond_rows[d]);
    for (const auto& e : mine.pair_history)
        twoWays(e.a, e.b, [&](int d) { frag[d].pair_history.push_back(e); });
    for (const auto& e : mine.wall_history)
        frag[destOf(e.id)].wall_history.push_back(e);
    for (const auto& e : mine.body_history)
        frag[destOf(e.id)].body_history.push_back(e);
    const Messages out =
        packFor(_size, _rank, [&](int d, codec::Bytes& bytes) { codec::pack(frag[d], bytes); });
    mine = SimulationState{};
    const auto t_comm = Clock::now();
    const Messages in = exchange(_comm, out, _bytes_sent);
    _comm_seconds += secondsSince(t_comm);
    // what stays here is taken over unpacked
    std::vector<SimulationState> parts;
    parts.push_back(std::move(frag[_rank]));
    for (int src = 0; src < _size; ++src)
        if (src != _rank && in.count[src] > 0)
        {
            std::size_t off = 0;
            parts.push_back(codec::unpack(in.of(src), off));
        }
    frag.clear();
    Distribution result;
    result.owned = codec::merge(std::move(parts));

    // Ghosts: every owned particle goes to each rank owning a cell within range of it.
    const ParticleStore& owned = result.owned.particles;
    const Ownership ownership(_size, std::vector<int>(owned.size(), _rank), owned.gid);
    // Only cells that hold particles need ghosts: a rank's particles are all in its occupied
    // cells now, and until the next rebuild its neighbour list and ghosts stay as they are,
    // so cells that are empty now may count as this rank's own. In a sparse load (stalks in a
    // crusher chamber) that spares messages to the owners of empty neighbouring cells.
    std::vector<std::uint8_t> occupied(static_cast<std::size_t>(_grid->numCells()), 0);
    for (const Vec3& x : owned.position)
        occupied[static_cast<std::size_t>(_grid->cellOf(x))] = 1;
    MPI_Allreduce(MPI_IN_PLACE, occupied.data(), checkedInt(occupied.size(), "occupancy"),
                  MPI_UINT8_T, MPI_MAX, _comm);
    std::vector<int> halo_part = _part;
    for (std::size_t c = 0; c < halo_part.size(); ++c)
        if (!occupied[c])
            halo_part[c] = _rank;
    const Halo halo(*_grid, halo_part, ownership, owned.position);
    _send_ranks = halo.lists().destinations(_rank);
    _send_rows.assign(_send_ranks.size(), {});
    for (std::size_t s = 0; s < _send_ranks.size(); ++s)
    {
        const auto idx = halo.exportIndices(_rank, _send_ranks[s]);
        _send_rows[s].assign(idx.begin(), idx.end());
    }
    const Messages ghost_out =
        packFor(_size, _rank,
                [&](int d, codec::Bytes& bytes)
                {
                    const auto it = std::lower_bound(_send_ranks.begin(), _send_ranks.end(), d);
                    if (it != _send_ranks.end() && *it == d)
                        codec::packParticles(owned, _send_rows[it - _send_ranks.begin()], bytes);
                });
    const auto t_ghost = Clock::now();
    const Messages ghost_in = exchange(_comm, ghost_out, _bytes_sent);
    _comm_seconds += secondsSince(t_ghost);
    _recv_ranks.clear();
    _recv_count.clear();
    _recv_first.clear();
    for (int src = 0; src < _size; ++src)
    {
        if (ghost_in.count[src] == 0)
            continue;
        const std::size_t first = result.ghosts.size();
        std::size_t off = 0;
        codec::unpackParticles(ghost_in.of(src), off, result.ghosts);
        _recv_ranks.push_back(src);
        _recv_first.push_back(first);
        _recv_count.push_back(result.ghosts.size() - first);
    }
    // Sorted by gid, so that the simulation's pass can visit owned and ghosts in gid order.
    std::vector<std::size_t> order(result.ghosts.size());
    std::iota(order.begin(), order.end(), 0);
    std::sort(order.begin(), order.end(),
              [&](std::size_t x, std::size_t y)
              { return result.ghosts.gid[x] < result.ghosts.gid[y]; });
    ParticleStore sorted;
    codec::appendParticles(sorted, result.ghosts, order);
    result.ghosts = std::move(sorted);
    _recv_slot.assign(order.size(), 0);
    for (std::size_t k = 0; k < order.size(); ++k)
        _recv_slot[order[k]] = k;
    result.ghosts.n_owned = 0;
    if (rebalanced)
    {
        std::uint64_t moved_all = moved;
        MPI_Allreduce(MPI_IN_PLACE, &moved_all, 1, MPI_UINT64_T, MPI_SUM, _comm);
        double took = secondsSince(t0);
        MPI_Allreduce(MPI_IN_PLACE, &took, 1, MPI_DOUBLE, MPI_MAX, _comm);
        _repartition_seconds = took;
        _lost_seconds = 0;
        _last_check = step;
        _events.push_back({step, before, _predicted_imbalance, moved_all, took});
    }
    return result;
}

void MpiDomain::updateGhosts(ParticleStore& p)
{
    const auto t0 = Clock::now();
    constexpr int kPerParticle = 9; // position, velocity, angular velocity
    _send_buf.resize(_send_ranks.size());
    _recv_buf.resize(_recv_ranks.size());
    std::vector<MPI_Request> req;
    req.reserve(_send_ranks.size() + _recv_ranks.size());
    for (std::size_t r = 0; r < _recv_ranks.size(); ++r)
    {
        _recv_buf[r].resize(kPerParticle * _recv_count[r]);
        req.emplace_back();
        MPI_Irecv(_recv_buf[r].data(), checkedInt(_recv_buf[r].size(), "ghost update"), MPI_DOUBLE,
                  _recv_ranks[r], 0, _comm, &req.back());
    }
    for (std::size_t s = 0; s < _send_ranks.size(); ++s)
    {
        std::vector<double>& buf = _send_buf[s];
        buf.resize(kPerParticle * _send_rows[s].size());
        double* out = buf.data();
        for (std::size_t i : _send_rows[s])
        {
            for (const Vec3* v : {&p.position[i], &p.velocity[i], &p.angular_velocity[i]})
            {
                out[0] = (*v)[0];
                out[1] = (*v)[1];
                out[2] = (*v)[2];
                out += 3;
            }
        }
        req.emplace_back();
        MPI_Isend(buf.data(), checkedInt(buf.size(), "ghost update"), MPI_DOUBLE, _send_ranks[s], 0,
                  _comm, &req.back());
        _bytes_sent += buf.size() * sizeof(double);
    }
    MPI_Waitall(static_cast<int>(req.size()), req.data(), MPI_STATUSES_IGNORE);
    for (std::size_t r = 0; r < _recv_ranks.size(); ++r)
    {
        const double* in = _recv_buf[r].data();
        for (std::size_t g = 0; g < _recv_count[r]; ++g)
        {
            const std::size_t i = p.n_owned + _recv_slot[_recv_first[r] + g];
            p.position[i] = Vec3(in[0], in[1], in[2]);
            p.velocity[i] = Vec3(in[3], in[4], in[5]);
            p.angular_velocity[i] = Vec3(in[6], in[7], in[8]);
            in += kPerParticle;
        }
    }
    _comm_seconds += secondsSince(t0);
}

bool MpiDomain::rebalanceDue(double seconds_per_step, std::int64_t step)
{
    // every rank knows the step and the last partition: no message unless it may be due
    if (step - _last_repartition < _opt.rebalance_interval)
        return false;
    double v[2] = {seconds_per_step, seconds_per_step};
    MPI_Allreduce(MPI_IN_PLACE, &v[0], 1, MPI_DOUBLE, MPI_MAX, _comm);
    MPI_Allreduce(MPI_IN_PLACE, &v[1], 1, MPI_DOUBLE, MPI_SUM, _comm);
    // the steps since the last measurement are charged at this measurement's rate
    const double mean = v[1] / _size;
    _lost_seconds += (v[0] - mean) * static_cast<double>(step - _last_check);
    _last_check = step;
    _rebalance_requested = v[1] > 0 && v[0] * _size / v[1] > _opt.rebalance_threshold && paidBack();
    return _rebalance_requested;
}

std::vector<RebalanceEvent> MpiDomain::takeRebalanceEvents()
{
    std::vector<RebalanceEvent> out;
    out.swap(_events);
    return out;
}

} // namespace stalkdem::decomposition
