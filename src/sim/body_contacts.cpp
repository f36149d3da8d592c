#include "sim/body_contacts.hpp"

#include <algorithm>

namespace stalkdem
{

void BodyContacts::init(const mesh::BodySystem& bodies, std::size_t particles)
{
    _body.clear();
    _near.clear();
    _body.reserve(bodies.size());
    for (std::size_t b = 0; b < bodies.size(); ++b)
    {
        const mesh::TriangleMesh& m = bodies.spec(b).mesh;
        PerBody pb{mesh::MeshTopology(m), mesh::TriangleQuery(m), {}, {}, {}, {}, {}, {}};
        pb.lo = Vec3::Constant(INFINITY);
        pb.hi = Vec3::Constant(-INFINITY);
        for (const Vec3& v : m.vertices)
        {
            pb.lo = pb.lo.cwiseMin(v);
            pb.hi = pb.hi.cwiseMax(v);
        }
        pb.offset.assign(particles + 1, 0);
        pb.history.resize(particles);
        _body.push_back(std::move(pb));
    }
    _builds = static_cast<std::size_t>(-1);
    clearLoads(bodies.size());
}

void BodyContacts::refresh(const mesh::BodySystem& bodies, const ParticleStore& p, double skin,
                           std::size_t neighbor_builds)
{
    const bool all = neighbor_builds != _builds;
    _builds = neighbor_builds;
    if (all)
        _near.assign(p.n_owned, 0);
    for (std::size_t b = 0; b < _body.size(); ++b)
        if (all || bodies.maxDisplacement(b, _body[b].cached_pose, bodies.pose(b)) > 0.5 * skin)
            rebuild(bodies, b, p, skin);
}

void BodyContacts::rebuild(const mesh::BodySystem& bodies, std::size_t b, const ParticleStore& p,
                           double skin)
{
    // A particle has moved at most skin/2 since the neighbour build and the body at most
    // skin/2 since this rebuild, so every triangle it can touch before the next rebuild lies
    // within radius + skin of it now.
    PerBody& pb = _body[b];
    pb.cached_pose = bodies.pose(b);
    pb.offset.assign(p.n_owned + 1, 0);
    pb.faces.clear();
    pb.history.resize(p.n_owned);
    // A particle not yet marked for the other bodies counts as near all of them.
    _near.resize(p.n_owned, ~std::uint64_t{0});
    const std::uint64_t bit = nearBit(b);
    for (std::size_t i = 0; i < p.n_owned; ++i)
    {
        // held and retired particles touch no body (Simulation::accumulate skips them)
        if (meetsSurroundings(p.motion[i]))
        {
            const Vec3 x = pb.cached_pose.inverse(p.position[i]);
            const Vec3 reach = Vec3::Constant(p.radius[i] + skin);
            const Vec3 lo = x - reach, hi = x + reach;
            if ((lo.array() <= pb.hi.array()).all() && (hi.array() >= pb.lo.array()).all())
            {
                pb.query.facesInBox(lo, hi, _found);
                pb.faces.insert(pb.faces.end(), _found.begin(), _found.end());
            }
        }
        pb.offset[i + 1] = static_cast<std::uint32_t>(pb.faces.size());
        if (pb.offset[i] != pb.offset[i + 1] || !pb.history[i].empty())
            _near[i] |= bit;
        else if (b < kSharedBit) // a shared bit may still be another body's
            _near[i] &= ~bit;
    }
}

std::vector<mesh::BodyLoad> BodyContacts::loads() const
{
    std::vector<mesh::BodyLoad> out(_sums.size() / kSumsPerBody);
    for (std::size_t b = 0; b < out.size(); ++b)
    {
        const ExactSum* s = _sums.data() + kSumsPerBody * b;
        out[b].force = Vec3(s[0].value(), s[1].value(), s[2].value());
        out[b].torque = Vec3(s[3].value(), s[4].value(), s[5].value());
        out[b].power = s[6].value();
    }
    return out;
}

std::size_t BodyContacts::touching() const
{
    std::size_t n = 0;
    for (const PerBody& pb : _body)
        for (const auto& h : pb.history)
            n += h.size();
    return n;
}

} // namespace stalkdem
