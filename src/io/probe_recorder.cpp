#include "io/probe_recorder.hpp"

#include <fmt/format.h>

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
    : _comm(comm), _exact(comm)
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

std::vector<double> ProbeRecorder::pairRow(const Probe& pr, const Simulation& sim) const
{
    // The two particles may be owned by different ranks, or one may be out of the other's
    // ghost range (a pair apart, a broken bond): each owner gives its particle's position and
    // radius, the owner of a the contact or bond values, and rank 0 forms the row from the
    // sums, so that the row does not depend on where the particles are.
    const ParticleStore& p = sim.particles();
    const GlobalId ga = std::min(pr.spec.ids[0], pr.spec.ids[1]);
    const GlobalId gb = std::max(pr.spec.ids[0], pr.spec.ids[1]);
    // [x_a (3), r_a, x_b (3), r_b, found, intact, force or bond normal force (3), bond shear
    // force (3), |twist|, |bend|, sigma_max, tau_max]
    std::vector<double> v(22, 0.0);
    for (const auto& [id, at] : {std::pair{ga, 0}, std::pair{gb, 4}})
        if (const auto i = sim.localIndex(id); i && *i < p.n_owned)
        {
            for (int c = 0; c < 3; ++c)
                v[at + c] = p.position[*i][c];
            v[at + 3] = p.radius[*i];
        }
    if (const auto i = sim.localIndex(ga); i && *i < p.n_owned)
    {
        if (pr.spec.type == deck::ProbeType::kPair)
        {
            if (const auto probe = sim.pairProbe(ga, gb))
                for (int c = 0; c < 3; ++c)
                    v[10 + c] = probe->force[c];
        }
        else if (const auto k = sim.bondIndex(ga, gb))
        {
            const BondStore& b = sim.bonds();
            v[8] = 1.0;
            v[9] = b.state[*k] == BondBreakMode::kIntact ? 1.0 : 0.0;
            for (int c = 0; c < 3; ++c)
            {
                v[10 + c] = b.normal_force[*k][c];
                v[13 + c] = b.shear_force[*k][c];
            }
            v[16] = b.twist_moment[*k].norm();
            v[17] = b.bend_moment[*k].norm();
            v[18] = b.sigma_max[*k];
            v[19] = b.tau_max[*k];
        }
    }
    int size = 1;
    MPI_Comm_size(_comm, &size);
    if (size > 1)
        MPI_Reduce(_rank == 0 ? MPI_IN_PLACE : v.data(), v.data(), static_cast<int>(v.size()),
                   MPI_DOUBLE, MPI_SUM, 0, _comm);
    const Vec3 xa(v[0], v[1], v[2]), xb(v[4], v[5], v[6]);
    const Vec3 d = xb - xa;
    const double dist = d.norm();
    const Vec3 f(v[10], v[11], v[12]);
    if (pr.spec.type == deck::ProbeType::kPair)
    {
        std::vector<double> row{v[3] + v[7] - dist, -f.dot(d / dist)};
        push(row, f);
        return row;
    }
    if (v[8] == 0.0)
        return {0.0, dist, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0};
    const Vec3 shear(v[13], v[14], v[15]);
    std::vector<double> row{v[9],  dist, f.dot(d.normalized()), shear.norm(), v[16], v[17],
                            v[18], v[19]};
    push(row, f);
    push(row, shear);
    return row;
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
    case deck::ProbeType::kBond:
        row = pairRow(pr, sim);
        break;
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
        _exact.reduce(sum, 0);
        const double count = sum[0].value();
        row.push_back(count);
        for (std::size_t c = 1; c < 10; ++c)
            row.push_back(c >= 4 && count > 0 ? sum[c].value() / count : sum[c].value());
        break;
    }
    }
    int size = 1;
    MPI_Comm_size(_comm, &size);
    // Single-owner values: the other ranks add zeros (exact). Group, pair and bond rows are
    // reduced above.
    if (size > 1 && pr.spec.type == deck::ProbeType::kParticle)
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
