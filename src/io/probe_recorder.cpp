#include "io/probe_recorder.hpp"

#include <fmt/format.h>

#include "decomposition/exact_reduce.hpp"

#include <array>
#include <cmath>
#include <numbers>

namespace stalkdem::io
{

namespace
{

std::vector<std::string> columnsFor(const deck::ProbeSpec& s)
{
    std::vector<std::string> c{"time", "step"};
    auto vec = [&](const std::string& base)
    {
        for (const char* ax : {"x", "y", "z"})
            c.push_back(base + "_" + ax);
    };
    switch (s.type)
    {
    case deck::ProbeType::kParticle:
        for (GlobalId id : s.ids)
            for (const char* q : {"pos", "vel", "omega", "force", "torque"})
                vec(fmt::format("p{}_{}", id, q));
        break;
    case deck::ProbeType::kPair:
        c.insert(c.end(), {"overlap", "normal_force"});
        vec("force");
        break;
    case deck::ProbeType::kBond:
        c.insert(c.end(), {"intact", "distance", "normal_force", "shear_force", "twist_moment",
                           "bend_moment", "sigma_max", "tau_max"});
        vec("normal_force");
        vec("shear_force");
        break;
    case deck::ProbeType::kGroup:
        c.push_back("count");
        vec("force");
        vec("mean_pos");
        vec("mean_vel");
        break;
    }
    return c;
}

void push(std::vector<double>& row, const Vec3& v)
{
    row.insert(row.end(), {v.x(), v.y(), v.z()});
}

} // namespace

ProbeRecorder::ProbeRecorder(const std::filesystem::path& dir,
                             const std::vector<deck::ProbeSpec>& specs, double dt,
                             std::optional<double> resume_time, MPI_Comm comm)
    : _comm(comm)
{
    MPI_Comm_rank(_comm, &_rank);
    for (const auto& s : specs)
    {
        Probe p;
        p.spec = s;
        p.every = std::max<std::int64_t>(1, std::llround(s.interval / dt));
        std::optional<CsvResume> resume;
        if (resume_time)
            resume = CsvResume{0, *resume_time}; // column 0 is the time
        if (_rank == 0)
            p.csv = std::make_unique<CsvWriter>(dir / ("probe_" + s.name + ".csv"), columnsFor(s),
                                                resume);
        _probes.push_back(std::move(p));
    }
}

void ProbeRecorder::sample(const Simulation& sim, bool force)
{
    for (auto& p : _probes)
        if ((force || sim.stepCount() % p.every == 0) && p.last != sim.stepCount())
        {
            write(p, sim);
            p.last = sim.stepCount();
        }
}

void ProbeRecorder::write(Probe& pr, const Simulation& sim)
{
    // Each value comes from the one rank that owns it, the others add zeros (exact), so the
    // row is a sum over the ranks; group resultants are sums of every rank's share.
    const ParticleStore& p = sim.particles();
    const auto owned = [&](GlobalId id) -> std::optional<std::size_t>
    {
        const auto i = sim.localIndex(id);
        return i && *i < p.n_owned ? i : std::nullopt;
    };
    std::vector<double> row;
    switch (pr.spec.type)
    {
    case deck::ProbeType::kParticle:
        for (GlobalId id : pr.spec.ids)
        {
            const auto i = owned(id);
            for (const auto* f :
                 {&p.position, &p.velocity, &p.angular_velocity, &p.force, &p.torque})
                push(row, i ? (*f)[*i] : Vec3::Zero());
        }
        break;
    case deck::ProbeType::kPair:
    {
        const GlobalId a = std::min(pr.spec.ids[0], pr.spec.ids[1]);
        const auto probe = owned(a) ? sim.pairProbe(pr.spec.ids[0], pr.spec.ids[1]) : std::nullopt;
        const PairProbe v = probe.value_or(PairProbe{0.0, 0.0, Vec3::Zero()});
        row.insert(row.end(), {v.overlap, v.normal_force});
        push(row, v.force);
        break;
    }
    case deck::ProbeType::kBond:
    {
        const GlobalId a = std::min(pr.spec.ids[0], pr.spec.ids[1]);
        if (!owned(a))
        {
            row.assign(14, 0.0);
            break;
        }
        const auto k = sim.bondIndex(pr.spec.ids[0], pr.spec.ids[1]);
        const BondStore& b = sim.bonds();
        const auto ia = sim.localIndex(pr.spec.ids[0]), ib = sim.localIndex(pr.spec.ids[1]);
        const double dist = ia && ib ? (p.position[*ib] - p.position[*ia]).norm() : NAN;
        if (!k)
        {
            row.insert(row.end(), {0.0, dist, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0});
            row.resize(14);
            break;
        }
        const bool intact = b.state[*k] == BondBreakMode::kIntact;
        const Vec3 n = (p.position[b.b[*k]] - p.position[b.a[*k]]).normalized();
        row.insert(row.end(), {intact ? 1.0 : 0.0, dist, b.normal_force[*k].dot(n),
                               b.shear_force[*k].norm(), b.twist_moment[*k].norm(),
                               b.bend_moment[*k].norm(), b.sigma_max[*k], b.tau_max[*k]});
        push(row, b.normal_force[*k]);
        push(row, b.shear_force[*k]);
        break;
    }
    case deck::ProbeType::kGroup:
    {
        // Exact sums: the resultant has the same bits however the members are spread over
        // the ranks (a plain sum would change in the last bits with the rank count).
        std::array<ExactSum, 10> sum{};
        for (std::size_t i = 0; i < p.n_owned; ++i)
            if (p.group[i] == pr.spec.group)
            {
                sum[0].add(1.0);
                for (int c = 0; c < 3; ++c)
                {
                    sum[1 + c].add(p.force[i][c]);
                    sum[4 + c].add(p.position[i][c]);
                    sum[7 + c].add(p.velocity[i][c]);
                }
            }
        decomposition::reduceExact(sum, _comm, 0);
        const double count = sum[0].value();
        row.push_back(count);
        for (std::size_t c = 1; c < 10; ++c)
            row.push_back(c >= 4 && count > 0 ? sum[c].value() / count : sum[c].value());
        break;
    }
    }
    int size = 1;
    MPI_Comm_size(_comm, &size);
    // Single-owner values: the other ranks add zeros (exact). The group row is reduced above.
    if (size > 1 && pr.spec.type != deck::ProbeType::kGroup)
        MPI_Reduce(_rank == 0 ? MPI_IN_PLACE : row.data(), row.data(), static_cast<int>(row.size()),
                   MPI_DOUBLE, MPI_SUM, 0, _comm);
    if (_rank != 0)
        return;
    // A sum with +0 turns -0 into +0; done on one rank too, so that the files do not differ
    // in the sign of a zero with the rank count.
    for (double& v : row)
        v += 0.0;
    row.insert(row.begin(), {sim.time(), static_cast<double>(sim.stepCount())});
    pr.csv->row(row);
}

} // namespace stalkdem::io
