// Simulation::state() and restore(): the evolving state keyed by global ids, for checkpoints.
// Everything else a Simulation holds (neighbour lists, wall masks, candidate triangles, the
// pair-property table) is derived and rebuilt on restore.

#include "sim/simulation.hpp"
#include "sim/state_codec.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <iterator>
#include <map>
#include <numeric>
#include <stdexcept>

namespace stalkdem
{

SimulationState Simulation::state() const
{
    SimulationState s;
    s.step = _step;
    s.time = _time;
    s.bonds_formed = _bonds_formed;
    s.bonds_broken = _broken_total;
    s.contact_elastic = _contact_elastic;
    s.bond_elastic = _bond_elastic;
    s.dissipated = _dissipated;
    s.external_work = _external_work;
    s.first_past = _first_past;
    ParticleStore::fields([&](const char*, auto& out, const auto& in)
                          { out.assign(in.begin(), in.begin() + _p.n_owned); },
                          s.particles, _p);
    s.particles.n_owned = _p.n_owned;
    s.bonds = _bonds;
    const auto& pairs = _neighbors.pairs();
    // A pair that stopped interacting (a particle was retired since the build) has no spring.
    for (std::size_t k = 0; k < pairs.size(); ++k)
        if (_pair_history[k].squaredNorm() > 0.0 &&
            interacts(_p.motion[pairs[k].a], _p.motion[pairs[k].b]))
            s.pair_history.push_back({_p.gid[pairs[k].a], _p.gid[pairs[k].b], _pair_history[k]});
    for (std::uint32_t w = 0; w < _setup.walls.size(); ++w)
        for (std::size_t i = 0; i < _p.n_owned; ++i)
            if (_wall_touch[w][i])
                s.wall_history.push_back({w, _p.gid[i], _wall_history[w][i]});
    for (std::uint32_t b = 0; b < _bodies.size(); ++b)
    {
        s.bodies.push_back(_bodies.dynamics(b));
        for (std::size_t i = 0; i < _p.n_owned; ++i)
            for (const auto& h : _body_contacts.history(b, i))
                s.body_history.push_back({b, _p.gid[i], h.normal, h.disp});
    }
    return s;
}

namespace
{

std::size_t indexOf(const std::unordered_map<GlobalId, std::size_t>& index, GlobalId id,
                    const char* what)
{
    const auto it = index.find(id);
    if (it == index.end())
        throw std::invalid_argument(
            fmt::format("{} names particle {}, which this deck does not create", what, id));
    return it->second;
}

} // namespace

void Simulation::restore(const SimulationState& s)
{
    if (s.bodies.size() != _bodies.size())
        throw std::invalid_argument(fmt::format("the state holds {} bodies, the deck defines {}",
                                                s.bodies.size(), _bodies.size()));
    if (_ctx)
    {
        // Every rank passes the whole state (each reads the checkpoint); rank 0 hands it out
        // like the deck's particles.
        std::vector<GlobalId> ids = s.particles.gid;
        std::sort(ids.begin(), ids.end());
        // agreed by all ranks, so that none is left waiting for one that gave up
        if (_ctx->any(ids != _all_gids))
        {
            std::vector<GlobalId> odd;
            std::set_symmetric_difference(ids.begin(), ids.end(), _all_gids.begin(),
                                          _all_gids.end(), std::back_inserter(odd));
            throw std::invalid_argument(fmt::format(
                "the state holds {} particles, the deck creates {}{}", ids.size(), _all_gids.size(),
                odd.empty() ? std::string(" (a particle id appears twice)")
                            : fmt::format(" (particle {} is in only one of them)", odd.front())));
        }
        SimulationState mine;
        if (_ctx->rank() == 0)
            mine = s;
        const std::vector<std::int64_t> work(mine.particles.size(), 1);
        adopt(_ctx->distribute(std::move(mine), work, _domain, s.step));
    }
    else
    {
        if (s.particles.size() != _p.n_owned)
            throw std::invalid_argument(
                fmt::format("the state holds {} particles, the deck creates {}", s.particles.size(),
                            _p.n_owned));
        for (std::size_t k = 0; k < s.particles.size(); ++k)
        {
            const std::size_t i = indexOf(_index_of, s.particles.gid[k], "the state");
            ParticleStore::fields([&](const char*, auto& to, const auto& from) { to[i] = from[k]; },
                                  _p, s.particles);
        }
        deriveCompliances();
        buildPropertyClasses();
        _bonds = s.bonds;
        _bonds.a.resize(_bonds.size());
        _bonds.b.resize(_bonds.size());
        for (std::size_t k = 0; k < _bonds.size(); ++k)
        {
            _bonds.a[k] = indexOf(_index_of, _bonds.gid_a[k], "a bond");
            _bonds.b[k] = indexOf(_index_of, _bonds.gid_b[k], "a bond");
        }
        rebuildBondIncidence();
        _neighbors.build(_p, _setup.skin);
        remapHistory({}, {});
        applySprings(s);
    }
    _step = s.step;
    _time = s.time;
    _bonds_formed = s.bonds_formed;
    // The tallies continue on rank 0; the other ranks count from zero.
    const bool tallies = !_ctx || _ctx->rank() == 0;
    _broken_total = tallies ? s.bonds_broken : 0;
    _contact_elastic = tallies ? s.contact_elastic : 0.0;
    _bond_elastic = tallies ? s.bond_elastic : 0.0;
    _dissipated = tallies ? s.dissipated : 0.0;
    _external_work = tallies ? s.external_work : 0.0;
    if (s.first_past.size() != _first_past.size())
        throw std::invalid_argument(fmt::format(
            "the state has {} crossing-monitor times, the deck {} ([[planes]] and [outflow])",
            s.first_past.size(), _first_past.size()));
    _first_past = s.first_past;
    _zone_build = kNoZoneBuild; // positions and layout are new: look at every particle
    _events.clear();
    _bodies.setDynamics(s.bodies, _time);
}

void Simulation::adopt(Distribution d)
{
    ParticleStore& p = d.owned.particles;
    const std::size_t n_owned = p.size();
    std::vector<std::size_t> rows(d.ghosts.size());
    std::iota(rows.begin(), rows.end(), 0);
    codec::appendParticles(p, d.ghosts, rows);
    p.n_owned = n_owned;
    _p = std::move(p);
    rebuildIndex();
    deriveCompliances();
    buildPropertyClasses();
    _bonds = std::move(d.owned.bonds);
    _bonds.a.resize(_bonds.size());
    _bonds.b.resize(_bonds.size());
    std::string lost;
    for (std::size_t k = 0; k < _bonds.size(); ++k)
    {
        const auto ia = localIndex(_bonds.gid_a[k]), ib = localIndex(_bonds.gid_b[k]);
        if ((!ia || !ib) && _bonds.state[k] == BondBreakMode::kIntact && lost.empty())
            lost = fmt::format(
                "the bond between particles {} and {} has lost particle {}: it is neither "
                "owned nor a ghost on rank {} (interaction range {} m)",
                _bonds.gid_a[k], _bonds.gid_b[k], ia ? _bonds.gid_b[k] : _bonds.gid_a[k],
                _ctx ? _ctx->rank() : 0, _domain.interaction_range);
        _bonds.a[k] = ia.value_or(kNoParticle);
        _bonds.b[k] = ib.value_or(kNoParticle);
    }
    // Every rank stops together (none is left waiting in a collective for the others).
    const bool any_lost = _ctx ? _ctx->any(!lost.empty()) : !lost.empty();
    if (any_lost)
        throw std::runtime_error(lost.empty() ? "an intact bond lost a particle on another rank"
                                              : lost);
    rebuildBondIncidence();
    const std::size_t n = _p.size();
    _wall_history.assign(_setup.walls.size(), std::vector<Vec3>(n, Vec3::Zero()));
    _wall_touch.assign(_setup.walls.size(), std::vector<std::uint8_t>(n, 0));
    _wall_force.assign(n, Vec3::Zero());
    _neighbors.build(_p, _setup.skin);
    remapHistory({}, {});
    applySprings(d.owned);
}

void Simulation::applySprings(const SimulationState& s)
{
    const auto& pairs = _neighbors.pairs();
    // Springs are matched by gids; the pair list is searched through a's incidence row.
    const auto& inc = _neighbors.incidence();
    for (const auto& e : s.pair_history)
    {
        const auto ia = localIndex(e.a), ib = localIndex(e.b);
        // A particle retired in this step may still have been an unretired ghost where the
        // spring was packed: the pair stopped interacting and its spring is dropped.
        if (ia && ib && !interacts(_p.motion[*ia], _p.motion[*ib]))
            continue;
        bool ok = false;
        if (ia && ib)
            for (std::uint32_t x = inc.offset[*ia]; x < inc.offset[*ia + 1] && !ok; ++x)
            {
                const std::uint32_t k = inc.entry[x] >> 1;
                if (pairs[k].a == *ia && pairs[k].b == *ib)
                {
                    _pair_history[k] = e.disp;
                    _pair_active[k] = PairState::kCarried;
                    ok = true;
                }
            }
        if (!ok)
            throw std::invalid_argument(fmt::format(
                "the contact between particles {} and {} is not a neighbour pair of the "
                "restored positions (state and deck do not belong together)",
                e.a, e.b));
    }
    for (const auto& e : s.wall_history)
    {
        if (e.wall >= _setup.walls.size())
            throw std::invalid_argument(fmt::format("the state names wall {}, the deck has {}",
                                                    e.wall, _setup.walls.size()));
        const std::size_t i = indexOf(_index_of, e.id, "a wall contact");
        _wall_touch[e.wall][i] = 1;
        _wall_history[e.wall][i] = e.disp;
    }
    _wall_mask.clear();

    _body_contacts.init(_bodies, _p.size());
    for (const auto& e : s.body_history)
    {
        if (e.body >= _bodies.size())
            throw std::invalid_argument(
                fmt::format("the state names body {}, the deck has {}", e.body, _bodies.size()));
        const std::size_t i = indexOf(_index_of, e.id, "a body contact");
        auto h = _body_contacts.history(e.body, i);
        h.push_back({e.normal, e.disp});
        _body_contacts.setHistory(e.body, i, std::move(h));
    }
}

} // namespace stalkdem
