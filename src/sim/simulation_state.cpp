// Simulation::state() and restore(): the evolving state keyed by global ids, for checkpoints.
// Everything else a Simulation holds (neighbour lists, wall masks, candidate triangles, the
// pair-property table) is derived and rebuilt on restore.

#include "sim/simulation.hpp"

#include <fmt/format.h>

#include <map>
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
    ParticleStore::fields([&](const char*, auto& out, const auto& in)
                          { out.assign(in.begin(), in.begin() + _p.n_owned); },
                          s.particles, _p);
    s.particles.n_owned = _p.n_owned;
    s.bonds = _bonds;
    const auto& pairs = _neighbors.pairs();
    for (std::size_t k = 0; k < pairs.size(); ++k)
        if (_pair_history[k].squaredNorm() > 0.0)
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
    if (s.particles.size() != _p.n_owned)
        throw std::invalid_argument(fmt::format("the state holds {} particles, the deck creates {}",
                                                s.particles.size(), _p.n_owned));
    if (s.bodies.size() != _bodies.size())
        throw std::invalid_argument(fmt::format("the state holds {} bodies, the deck defines {}",
                                                s.bodies.size(), _bodies.size()));
    for (std::size_t k = 0; k < s.particles.size(); ++k)
    {
        const std::size_t i = indexOf(_index_of, s.particles.gid[k], "the state");
        ParticleStore::fields([&](const char*, auto& to, const auto& from) { to[i] = from[k]; }, _p,
                              s.particles);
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
    _step = s.step;
    _time = s.time;
    _bonds_formed = s.bonds_formed;
    _broken_total = s.bonds_broken;
    _contact_elastic = s.contact_elastic;
    _bond_elastic = s.bond_elastic;
    _dissipated = s.dissipated;
    _external_work = s.external_work;
    _events.clear();
    _bodies.setDynamics(s.bodies, _time);

    _neighbors.build(_p, _setup.skin);
    remapHistory({}, {});
    std::map<std::pair<GlobalId, GlobalId>, Vec3> springs;
    for (const auto& e : s.pair_history)
        springs[{e.a, e.b}] = e.disp;
    const auto& pairs = _neighbors.pairs();
    for (std::size_t k = 0; k < pairs.size() && !springs.empty(); ++k)
        if (auto it = springs.find({_p.gid[pairs[k].a], _p.gid[pairs[k].b]}); it != springs.end())
        {
            _pair_history[k] = it->second;
            _pair_active[k] = PairState::kCarried;
            springs.erase(it);
        }
    if (!springs.empty())
        throw std::invalid_argument(fmt::format(
            "the contact between particles {} and {} is not a neighbour pair of the restored "
            "positions (state and deck do not belong together)",
            springs.begin()->first.first, springs.begin()->first.second));

    for (auto& touch : _wall_touch)
        std::fill(touch.begin(), touch.end(), 0);
    for (auto& hist : _wall_history)
        std::fill(hist.begin(), hist.end(), Vec3::Zero());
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
