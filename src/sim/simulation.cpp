#include "sim/simulation.hpp"

#include "physics/materials.hpp"
#include "physics/timestep.hpp"

#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <limits>
#include <map>
#include <numbers>
#include <numeric>
#include <stdexcept>

namespace stalkdem
{

namespace
{

/// Contact-point velocity of body j relative to body i; the contact point lies at arm_i from
/// i along n and at arm_j from j against n.
[[gnu::always_inline]] inline Vec3 relativeContactVelocity(const Vec3& vi, const Vec3& wi,
                                                           double arm_i, const Vec3& vj,
                                                           const Vec3& wj, double arm_j,
                                                           const Vec3& n)
{
    // (vj - arm_j wj x n) - (vi + arm_i wi x n), written out per component: the same
    // operations in the same order as the Eigen expression, without its SSE2 shuffles.
    const double cj[3] = {wj[1] * n[2] - wj[2] * n[1], wj[2] * n[0] - wj[0] * n[2],
                          wj[0] * n[1] - wj[1] * n[0]};
    const double ci[3] = {wi[1] * n[2] - wi[2] * n[1], wi[2] * n[0] - wi[0] * n[2],
                          wi[0] * n[1] - wi[1] * n[0]};
    return Vec3((vj[0] - arm_j * cj[0]) - (vi[0] + arm_i * ci[0]),
                (vj[1] - arm_j * cj[1]) - (vi[1] + arm_i * ci[1]),
                (vj[2] - arm_j * cj[2]) - (vi[2] + arm_i * ci[2]));
}

std::size_t pairKey(std::size_t i, std::size_t j, std::size_t n)
{
    return i * n + j;
}

} // namespace

Simulation::Simulation(Setup setup, ParallelContext* context)
    : _setup(std::move(setup)), _p(_setup.particles), _ctx(context)
{
    const std::size_t n = _p.size();
    rebuildIndex();
    deriveCompliances();
    const std::size_t nm = _setup.interactions.materials();
    _coefficients.assign(nm * nm, PairCoefficients{});
    for (std::size_t a = 0; a < nm; ++a)
        for (std::size_t b = 0; b < nm; ++b)
            if (const auto& it = _setup.interactions.get(a, b))
                _coefficients[pairKey(a, b, nm)] = {physics::dampingBeta(it->restitution),
                                                    it->friction, it->rolling_friction,
                                                    it->eff_youngs, it->eff_shear};
    _wall_history.assign(_setup.walls.size(), std::vector<Vec3>(n, Vec3::Zero()));
    _wall_force.assign(n, Vec3::Zero());
    for (const PlaneWall& wall : _setup.walls)
    {
        _wall_normal_compliance.push_back(
            physics::normalCompliance(wall.youngs_modulus, wall.poisson_ratio));
        _wall_shear_compliance.push_back(
            physics::shearCompliance(wall.youngs_modulus, wall.poisson_ratio));
    }
    _wall_point_now.resize(_setup.walls.size());
    _bodies = mesh::BodySystem(_setup.bodies, _setup.gravity);
    _body_contacts.init(_bodies, n);
    for (const mesh::BodySpec& body : _setup.bodies)
    {
        _body_normal_compliance.push_back(
            physics::normalCompliance(body.youngs_modulus, body.poisson_ratio));
        _body_shear_compliance.push_back(
            physics::shearCompliance(body.youngs_modulus, body.poisson_ratio));
    }
    _wall_touch.assign(_setup.walls.size(), std::vector<std::uint8_t>(n, 0));
    buildPropertyClasses();
    _first_past.assign(_setup.monitors.size() + 1, std::numeric_limits<double>::infinity());

    if (_ctx)
    {
        // Every rank built every particle from the deck; rank 0 hands them all out.
        _all_gids = _p.gid;
        std::sort(_all_gids.begin(), _all_gids.end());
        _domain = domainSpec();
        SimulationState mine;
        std::vector<std::int64_t> work;
        if (_ctx->rank() == 0)
        {
            // The first partition weighs each particle with its contact candidates and the
            // bonds it will form, as later ones do: a pile or a stalk is balanced from step 0.
            mine.particles = _p;
            _neighbors.build(_p, _setup.skin);
            work = particleWork();
            if (_setup.bonding.enabled)
                for (const IndexPair& pr : bondCandidates())
                {
                    ++work[pr.a];
                    ++work[pr.b];
                }
        }
        adopt(_ctx->distribute(std::move(mine), work, _domain, 0));
    }
    else
    {
        _neighbors.build(_p, _setup.skin);
        remapHistory({}, {});
    }
    if (_setup.bonding.enabled && _setup.bonding.time <= 0.0)
        formBonds();
    // The initial evaluation must not advance incremental state (bond forces, contact springs,
    // work and dissipation tallies): no time has passed, so every increment uses dt = 0.
    // Otherwise the first step would count the initial velocities twice (F = 2 k v dt).
    const double dt = _setup.dt;
    _setup.dt = 0.0;
    computeForces();
    _setup.dt = dt;
}

void Simulation::deriveCompliances()
{
    _normal_compliance.resize(_p.size());
    _shear_compliance.resize(_p.size());
    for (std::size_t i = 0; i < _p.size(); ++i)
    {
        _normal_compliance[i] =
            physics::normalCompliance(_p.youngs_modulus[i], _p.poisson_ratio[i]);
        _shear_compliance[i] = physics::shearCompliance(_p.youngs_modulus[i], _p.poisson_ratio[i]);
    }
}

void Simulation::rebuildIndex()
{
    _index_of.clear();
    _index_of.reserve(_p.size());
    for (std::size_t i = 0; i < _p.size(); ++i)
        if (!_index_of.emplace(_p.gid[i], i).second)
            throw std::invalid_argument("duplicate particle id " + std::to_string(_p.gid[i]));
}

DomainSpec Simulation::domainSpec() const
{
    DomainSpec d;
    d.lo = Vec3::Constant(INFINITY);
    d.hi = Vec3::Constant(-INFINITY);
    double r = 0, rc_bond = 0, rc_after = 0;
    for (std::size_t i = 0; i < _p.size(); ++i)
    {
        d.lo = d.lo.cwiseMin(_p.position[i]);
        d.hi = d.hi.cwiseMax(_p.position[i]);
        r = std::max(r, _p.radius[i]);
        rc_bond = std::max(rc_bond, _p.contact_radius_bonding[i]);
        rc_after = std::max(rc_after, _p.contact_radius_after[i]);
    }
    // The bodies' boxes: a crusher's particles spread from the inlet through the chamber.
    for (std::size_t b = 0; b < _bodies.size(); ++b)
        for (const Vec3& v : _bodies.spec(b).mesh.vertices)
        {
            const Vec3 x = _bodies.pose(b).apply(v);
            d.lo = d.lo.cwiseMin(x);
            d.hi = d.hi.cwiseMax(x);
        }
    if (_p.size() == 0 && _bodies.size() == 0)
        d.lo = d.hi = Vec3::Zero();
    // Contacts reach r_a + r_b + skin; bonds form within rc_a + rc_b of the bonding radii
    // (the positions may have moved skin since the rebuild) and break beyond the sum of the
    // after-bonding radii.
    double reach = 2.0 * r;
    if (_setup.bonding.enabled)
        reach = std::max({reach, 2.0 * rc_bond, 2.0 * rc_after});
    d.interaction_range = reach + _setup.skin;
    d.lo -= Vec3::Constant(d.interaction_range);
    d.hi += Vec3::Constant(d.interaction_range);
    return d;
}

std::vector<std::int64_t> Simulation::particleWork() const
{
    // 1 for the particle's own update plus its share of pairs and bonds (from the lists'
    // rows): what the force pass spends on it.
    std::vector<std::int64_t> work(_p.n_owned, 1);
    const Incidence& inc = _neighbors.incidence();
    for (std::size_t i = 0; i < _p.n_owned && i + 1 < inc.offset.size(); ++i)
        work[i] += inc.offset[i + 1] - inc.offset[i];
    for (std::size_t k = 0; k < _bonds.size(); ++k)
        if (_bonds.a[k] != kNoParticle && _bonds.b[k] != kNoParticle && bondEvaluated(k))
        {
            if (_bonds.a[k] < _p.n_owned)
                ++work[_bonds.a[k]];
            if (_bonds.b[k] < _p.n_owned)
                ++work[_bonds.b[k]];
        }
    return work;
}

std::vector<std::int64_t> Simulation::particleCost() const
{
    std::vector<std::int64_t> work = particleWork();
    const double total = static_cast<double>(std::accumulate(work.begin(), work.end(), 0L));
    if (_force_steps == 0 || total <= 0)
        return work;
    const double ns_per_unit = 1e9 * _force_seconds / static_cast<double>(_force_steps) / total;
    for (std::int64_t& w : work)
        w = std::max<std::int64_t>(1, std::llround(static_cast<double>(w) * ns_per_unit));
    return work;
}

void Simulation::redistribute()
{
    adopt(_ctx->distribute(state(), particleCost(), _domain, _step));
    _force_seconds = 0;
    _force_steps = 0;
}

void Simulation::step()
{
    kick(0.5 * _setup.dt);
    drift();
    _time = static_cast<double>(_step + 1) * _setup.dt;
    ++_step;
    _bodies.updatePoses(_time);
    updateZones();
    updateNeighbors();
    if (_setup.bonding.enabled && !_bonds_formed && _time >= _setup.bonding.time)
        formBonds();
    if (_ctx)
    {
        // Timed for the load balance: the partition never changes the results, so measured
        // times may steer it.
        const auto t0 = std::chrono::steady_clock::now();
        computeForces();
        _force_seconds +=
            std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
        ++_force_steps;
    }
    else
        computeForces();
    kick(0.5 * _setup.dt);
}

void Simulation::kick(double half_dt)
{
    _bodies.kick(half_dt);
    for (std::size_t i = 0; i < _p.n_owned; ++i)
    {
        if (!integrated(_p.motion[i]))
            continue; // their velocities are the prescribed ones and stay so
        if (_p.motion[i] & kPrescribedTranslation)
            _p.velocity[i] = _p.prescribed_velocity[i];
        else
            _p.velocity[i] += (half_dt / _p.mass[i]) * _p.force[i];
        if (_p.motion[i] & kPrescribedRotation)
            _p.angular_velocity[i] = _p.prescribed_omega[i];
        else
            _p.angular_velocity[i] += (half_dt / _p.inertia[i]) * _p.torque[i];
    }
}

void Simulation::drift()
{
    _bodies.drift(_setup.dt);
    for (std::size_t i = 0; i < _p.n_owned; ++i)
        _p.position[i] += _setup.dt * _p.velocity[i];
}

void Simulation::updateZones()
{
    const FeedSetup& feed = _setup.feed;
    const OutflowSetup& out = _setup.outflow;
    const std::size_t nm = _setup.monitors.size();
    // Monitors already crossed need no more looking at; one pass serves all planes.
    _pending_monitors.clear();
    for (std::size_t k = 0; k < nm; ++k)
        if (!std::isfinite(_first_past[k]))
            _pending_monitors.push_back(k);
    if (!feed.enabled && !out.enabled && _pending_monitors.empty())
        return;
    // Between two neighbour builds no particle moves more than skin/2 from where the list was
    // built plus one step (the list itself relies on that; a particle covering skin/4 in one
    // step would break it first). So at the first step after a build every particle is
    // looked at, which catches any already past a plane, and those within one skin of a plane
    // are noted; until the next build only they can cross one.
    const bool full = _zone_build != _neighbors.builds();
    if (full)
    {
        _zone_near.clear();
        _zone_build = _neighbors.builds();
    }
    const double band = _setup.skin;
    const auto near = [&](const Vec3& x)
    {
        bool n = (feed.enabled && std::abs(feed.release.side(x)) <= band) ||
                 (out.enabled && std::abs(out.plane.side(x)) <= band);
        for (const std::size_t k : _pending_monitors)
            n = n || std::abs(_setup.monitors[k].plane.side(x)) <= band;
        return n;
    };
    bool changed = false;
    const auto visit = [&](std::size_t i)
    {
        const Vec3& x = _p.position[i];
        std::uint8_t& m = _p.motion[i];
        if ((m & kHeld) && feed.release.side(x) <= 0.0)
        {
            // from here on the particle moves with the forces, at the feed velocity it has
            m = kFree;
            changed = true;
        }
        if (out.enabled && !(m & kRetired) && out.plane.side(x) < 0.0)
        {
            // The kinetic energy leaves with the particle: work done on the outside, so that
            // the energy balance still closes.
            _external_work -= 0.5 * _p.mass[i] * _p.velocity[i].squaredNorm() +
                              0.5 * _p.inertia[i] * _p.angular_velocity[i].squaredNorm();
            m = kRetired | kPrescribedTranslation | kPrescribedRotation;
            _p.prescribed_velocity[i] = _p.velocity[i] = Vec3::Zero();
            _p.prescribed_omega[i] = _p.angular_velocity[i] = Vec3::Zero();
            _first_past[nm] = std::min(_first_past[nm], _time);
            changed = true;
        }
        for (const std::size_t k : _pending_monitors)
            if (_setup.monitors[k].plane.side(x) > 0.0)
                _first_past[k] = _time;
    };
    if (full)
    {
        for (std::size_t i = 0; i < _p.n_owned; ++i)
        {
            visit(i);
            if (near(_p.position[i]))
                _zone_near.push_back(static_cast<std::uint32_t>(i));
        }
    }
    else
        for (const std::uint32_t i : _zone_near)
            visit(i);
    if (changed)
    {
        // Pairs that start or stop interacting: the lists are rebuilt in this step.
        _neighbors.invalidate();
        _active_bonds_stale = true;
    }
}

ZoneReport Simulation::zones() const
{
    const std::size_t nm = _setup.monitors.size();
    ZoneReport z;
    z.monitors.resize(nm);
    for (std::size_t i = 0; i < _p.n_owned; ++i)
    {
        const std::uint8_t m = _p.motion[i];
        if (m & kHeld)
        {
            ++z.held;
            z.held_mass.add(_p.mass[i]);
        }
        if (m & kRetired)
        {
            ++z.retired;
            z.retired_mass.add(_p.mass[i]);
        }
        for (std::size_t k = 0; k < nm; ++k)
            if (_setup.monitors[k].plane.side(_p.position[i]) > 0.0)
            {
                ++z.monitors[k].past;
                z.monitors[k].past_mass.add(_p.mass[i]);
            }
    }
    for (std::size_t k = 0; k < nm; ++k)
        z.monitors[k].first_time = _first_past[k];
    z.first_retired = _first_past[nm];
    return z;
}

void Simulation::updateNeighbors()
{
    if (_ctx)
    {
        // Ghost positions are those of the last step here, which only moves them less:
        // the owners decide, and every rank rebuilds together.
        // Every kBalanceCheckSteps the ranks compare their measured compute time; a rebalance
        // redistributes at once, a neighbour rebuild too.
        constexpr std::int64_t kBalanceCheckSteps = 100;
        const bool rebalance =
            _step % kBalanceCheckSteps == 0 && _force_steps > 0 &&
            _ctx->rebalanceDue(_force_seconds / static_cast<double>(_force_steps), _step);
        if (_ctx->any(_neighbors.needsRebuild(_p)) || rebalance)
            redistribute();
        else
            _ctx->updateGhosts(_p);
        return;
    }
    if (!_neighbors.needsRebuild(_p))
        return;
    const std::vector<IndexPair> old_pairs = _neighbors.pairs();
    const std::vector<Vec3> old_hist = _pair_history;
    _neighbors.build(_p, _setup.skin);
    remapHistory(old_pairs, old_hist);
}

void Simulation::remapHistory(const std::vector<IndexPair>& old_pairs,
                              const std::vector<Vec3>& old_hist)
{
    const auto& pairs = _neighbors.pairs();
    std::unordered_map<std::uint64_t, std::size_t> carried;
    const auto key = [&](const IndexPair& pr)
    { return (static_cast<std::uint64_t>(pr.a) << 32) | pr.b; };
    for (std::size_t k = 0; k < old_pairs.size(); ++k)
        if (old_hist[k].squaredNorm() > 0.0)
            carried.emplace(key(old_pairs[k]), k);
    _pair_history.assign(pairs.size(), Vec3::Zero());
    for (std::size_t k = 0; k < pairs.size() && !carried.empty(); ++k)
        if (auto it = carried.find(key(pairs[k])); it != carried.end())
            _pair_history[k] = old_hist[it->second];
    _pair_active.assign(pairs.size(), PairState::kApart);
    for (std::size_t k = 0; k < pairs.size() && !carried.empty(); ++k)
        if (_pair_history[k].squaredNorm() > 0.0)
            _pair_active[k] = PairState::kCarried;
    _pair_out.assign(pairs.size(), ForceTorque{});
    // With the owned particles and the ghosts each sorted by gid, a pass over all local
    // particles in gid order (a merge of the two runs) meets every owned particle's
    // lower-gid partners before it, in gid order, and then its own pairs.
    const auto owned_end = _p.gid.begin() + static_cast<std::ptrdiff_t>(_p.n_owned);
    _pairs_in_order = std::is_sorted(_p.gid.begin(), owned_end, std::less_equal<GlobalId>()) &&
                      std::is_sorted(owned_end, _p.gid.end(), std::less_equal<GlobalId>());
    _pass_order.resize(_pairs_in_order ? _p.size() : 0);
    if (_pairs_in_order)
    {
        std::size_t i = 0, g = _p.n_owned, k = 0;
        while (i < _p.n_owned || g < _p.size())
            _pass_order[k++] = static_cast<std::uint32_t>(
                g == _p.size() || (i < _p.n_owned && _p.gid[i] < _p.gid[g]) ? i++ : g++);
    }
    _pair_energy.assign(_pairs_in_order ? 0 : pairs.size(), {0.0, 0.0});
    _pair_first.assign(_p.size() + 1, 0);
    for (const IndexPair& pr : pairs)
        ++_pair_first[pr.a + 1];
    for (std::size_t i = 0; i < _p.size(); ++i)
        _pair_first[i + 1] += _pair_first[i];
}

std::vector<IndexPair> Simulation::bondCandidates() const
{
    double reach = 0.0;
    for (double r : _p.contact_radius_bonding)
        reach = std::max(reach, r);
    // Contact spheres that only touch (d == rc_a + rc_b: a lattice of spacing s with contact
    // radius s, as in the demo's 4 mm spacing and the paper's 4 mm contact radius) do not
    // overlap. A relative margin of 1e-9 stops round-off in the positions from bonding some
    // of those pairs and not others.
    constexpr double kTouchMargin = 1e-9;
    auto pairs = pairsWithin(
        _p, [&](std::uint32_t i) { return _p.contact_radius_bonding[i] * (1.0 - kTouchMargin); },
        reach);
    std::erase_if(
        pairs,
        [&](const IndexPair& pr)
        {
            return (pr.a >= _p.n_owned && pr.b >= _p.n_owned) ||
                   !_setup.bonding.params.get(_p.material[pr.a], _p.material[pr.b]).has_value();
        });
    // In (gid_a, gid_b) order: the order bonds are stored and their forces summed in.
    std::sort(pairs.begin(), pairs.end(),
              [&](const IndexPair& x, const IndexPair& y) {
                  return std::pair(_p.gid[x.a], _p.gid[x.b]) < std::pair(_p.gid[y.a], _p.gid[y.b]);
              });
    return pairs;
}

void Simulation::formBonds()
{
    for (const IndexPair& pr : bondCandidates())
    {
        physics::BondParams bp = *_setup.bonding.params.get(_p.material[pr.a], _p.material[pr.b]);
        const Vec3 d = _p.position[pr.b] - _p.position[pr.a];
        if (!_setup.effects.bond.empty())
            applyBondEffects(pr, bp);
        BondStore::Params params{
            bp.normal_stiffness, bp.shear_stiffness,
            bp.sigma_crit,       bp.tau_crit,
            bp.disk_radius,      _p.contact_radius_after[pr.a] + _p.contact_radius_after[pr.b],
            bp.fracture_energy};
        _bonds.add(_p.gid[pr.a], _p.gid[pr.b], pr.a, pr.b, params, d.normalized(), _time);
    }
    _bonds_formed = true;
    rebuildBondIncidence();
}

/// The effects library changes the parameters a bond forms with; the kernels never see it.
void Simulation::applyBondEffects(const IndexPair& pr, physics::BondParams& bp) const
{
    physics::BondSite site;
    site.gid_a = _p.gid[pr.a];
    site.gid_b = _p.gid[pr.b];
    site.material_a = _p.material[pr.a];
    site.material_b = _p.material[pr.b];
    site.position_a = _p.position[pr.a];
    site.position_b = _p.position[pr.b];
    site.stalk = _setup.effects.stalkOf(site.gid_a, site.gid_b);
    const physics::BondFactors f = physics::bondFactors(_setup.effects.bond, site);
    bp.normal_stiffness *= f.stiffness;
    bp.shear_stiffness *= f.stiffness;
    bp.sigma_crit *= f.strength;
    bp.tau_crit *= f.strength;
}

/// An intact bond whose particles interact: not inside a held piece, not with a retired
/// particle. The force loop evaluates exactly these (collectActiveBonds), and the load
/// balance counts them (particleWork).
bool Simulation::bondEvaluated(std::size_t k) const
{
    return _bonds.state[k] == BondBreakMode::kIntact &&
           interacts(_p.motion[_bonds.a[k]], _p.motion[_bonds.b[k]]);
}

void Simulation::collectActiveBonds()
{
    _active_bonds.clear();
    for (std::size_t k = 0; k < _bonds.size(); ++k)
    {
        if (_bonds.state[k] != BondBreakMode::kIntact)
            continue;
        if (bondEvaluated(k))
            _active_bonds.push_back(static_cast<std::uint32_t>(k));
        else if ((_p.motion[_bonds.a[k]] | _p.motion[_bonds.b[k]]) & kRetired)
        {
            // Every rank holding the bond sees the retired flag here (its owner at once, the
            // others on the ghost after the redistribution of this step) and marks it alike.
            // From now on its particles may part: it is a record like a broken bond.
            _bonds.state[k] = BondBreakMode::kDischarged;
            if (!_bonds_in_order)
            {
                _bond_slot[_bond_slot_a[k]] = ForceTorque{};
                _bond_slot[_bond_slot_b[k]] = ForceTorque{};
            }
        }
    }
    _active_bonds_stale = false;
}

void Simulation::rebuildBondIncidence()
{
    _active_bonds_stale = true;
    // A broken bond whose partner is on no list of this rank (kNoParticle) is only a record.
    std::vector<IndexPair> pairs;
    std::vector<std::uint32_t> bond_of;
    pairs.reserve(_bonds.size());
    for (std::size_t k = 0; k < _bonds.size(); ++k)
        if (_bonds.a[k] != kNoParticle && _bonds.b[k] != kNoParticle)
        {
            pairs.push_back(
                {static_cast<std::uint32_t>(_bonds.a[k]), static_cast<std::uint32_t>(_bonds.b[k])});
            bond_of.push_back(static_cast<std::uint32_t>(k));
        }
    _bond_incidence.build(pairs, _p.size(), _p.gid);
    for (std::uint32_t& e : _bond_incidence.entry)
        e = (bond_of[e >> 1] << 1) | (e & 1u);
    _bond_slot.assign(_bond_incidence.entry.size(), ForceTorque{});
    _bond_slot_a.assign(_bonds.size(), 0);
    _bond_slot_b.assign(_bonds.size(), 0);
    for (std::uint32_t e = 0; e < _bond_incidence.entry.size(); ++e)
        ((_bond_incidence.entry[e] & 1u) ? _bond_slot_b
                                         : _bond_slot_a)[_bond_incidence.entry[e] >> 1] = e;
    // With the bonds sorted by (gid_a, gid_b), the bond loop meets every particle's bonds in
    // its row order (lower partners first, both kinds by partner gid), whatever the local
    // order of the particles, and may add the bond forces straight onto the contact sums.
    _bonds_in_order = true;
    for (std::size_t k = 1; k < _bonds.size() && _bonds_in_order; ++k)
        _bonds_in_order = std::pair(_bonds.gid_a[k - 1], _bonds.gid_b[k - 1]) <
                          std::pair(_bonds.gid_a[k], _bonds.gid_b[k]);
}

void Simulation::buildPropertyClasses()
{
    /// Beyond this many classes the class-pair table would outgrow the caches it is meant to
    /// save trips to; the contacts then mix the properties per pair.
    constexpr std::size_t kMaxClasses = 64;
    const std::size_t n = _p.size();
    std::map<std::array<double, 5>, std::uint16_t> ids;
    std::vector<std::size_t> representative;
    _class.resize(n);
    for (std::size_t i = 0; i < n; ++i)
    {
        const std::array<double, 5> key{double(_p.material[i]), _p.radius[i], _p.mass[i],
                                        _normal_compliance[i], _shear_compliance[i]};
        const auto [it, added] = ids.emplace(key, static_cast<std::uint16_t>(ids.size()));
        if (added)
        {
            if (ids.size() > kMaxClasses)
            {
                _class.clear();
                return;
            }
            representative.push_back(i);
        }
        _class[i] = it->second;
    }
    _class_count = representative.size();
    _class_pair_props.resize(_class_count * _class_count);
    for (std::size_t ca = 0; ca < _class_count; ++ca)
        for (std::size_t cb = 0; cb < _class_count; ++cb)
            _class_pair_props[ca * _class_count + cb] =
                pairProperties(representative[ca], representative[cb]);
    const std::size_t nw = _setup.walls.size();
    const std::size_t nm = _setup.interactions.materials();
    _class_wall_props.resize(_class_count * nw);
    for (std::size_t c = 0; c < _class_count; ++c)
        for (std::size_t w = 0; w < nw; ++w)
        {
            const std::size_t i = representative[c];
            physics::PairProperties& pp = _class_wall_props[c * nw + w];
            pp.eff_radius = _p.radius[i];
            pp.eff_mass = _p.mass[i];
            pp.eff_youngs = 1.0 / (_normal_compliance[i] + _wall_normal_compliance[w]);
            pp.eff_shear = 1.0 / (_shear_compliance[i] + _wall_shear_compliance[w]);
            const PairCoefficients& co =
                _coefficients[pairKey(_p.material[i], _setup.walls[w].material, nm)];
            applyCoefficients(pp, co);
        }
}

physics::PairProperties Simulation::pairProperties(std::size_t a, std::size_t b) const
{
    const std::size_t nm = _setup.interactions.materials();
    const PairCoefficients& c = _coefficients[pairKey(_p.material[a], _p.material[b], nm)];
    physics::PairProperties pp;
    pp.eff_radius = physics::harmonicPair(_p.radius[a], _p.radius[b]);
    pp.eff_mass = physics::harmonicPair(_p.mass[a], _p.mass[b]);
    pp.eff_youngs = 1.0 / (_normal_compliance[a] + _normal_compliance[b]);
    pp.eff_shear = 1.0 / (_shear_compliance[a] + _shear_compliance[b]);
    applyCoefficients(pp, c);
    return pp;
}

void Simulation::computeForces()
{
    _contact_elastic = 0.0;
    _bond_elastic = 0.0;
    std::visit([&](const auto& m) { contactLoop(m); }, _setup.contact_model);
    std::visit([&](const auto& m) { bondLoop(m); }, _setup.bond_model);
    for (std::size_t w = 0; w < _setup.walls.size(); ++w)
        _wall_point_now[w] = _setup.walls[w].point + _time * _setup.walls[w].velocity;
    updateWallMasks();
    _body_contacts.refresh(_bodies, _p, _setup.skin, _neighbors.builds());
    _body_contacts.clearLoads(_bodies.size());
    std::visit([&](const auto& m) { accumulate(m); }, _setup.contact_model);
    // The body loads are exact sums: the same bits whichever rank added which particle.
    if (_ctx && _bodies.size() > 0)
        _ctx->sum(_body_contacts.loadSums());
    _bodies.setLoads(_body_contacts.loads(), _setup.dt);
}

physics::PairProperties Simulation::bodyProperties(std::size_t i, std::size_t b) const
{
    const std::size_t nm = _setup.interactions.materials();
    const PairCoefficients& c =
        _coefficients[pairKey(_p.material[i], _setup.bodies[b].material, nm)];
    physics::PairProperties pp;
    pp.eff_radius = _p.radius[i];
    pp.eff_mass = _p.mass[i];
    pp.eff_youngs = 1.0 / (_normal_compliance[i] + _body_normal_compliance[b]);
    pp.eff_shear = 1.0 / (_shear_compliance[i] + _body_shear_compliance[b]);
    applyCoefficients(pp, c);
    return pp;
}

void Simulation::updateWallMasks()
{
    const std::size_t nw = _setup.walls.size();
    bool stale = _wall_mask.size() != _p.n_owned || _wall_mask_builds != _neighbors.builds();
    for (std::size_t w = 0; w < nw && !stale; ++w)
        stale = (_wall_point_now[w] - _wall_point_at_mask[w]).squaredNorm() >
                0.25 * _setup.skin * _setup.skin;
    if (!stale)
        return;
    _wall_mask.assign(_p.n_owned, nw > 32 ? ~std::uint32_t{0} : 0u);
    _wall_point_at_mask = _wall_point_now;
    _wall_mask_builds = _neighbors.builds();
    if (nw > 32)
        return;
    for (std::size_t i = 0; i < _p.n_owned; ++i)
        for (std::size_t w = 0; w < nw; ++w)
        {
            const double gap = (_p.position[i] - _wall_point_now[w]).dot(_setup.walls[w].normal);
            // written so that a NaN gap counts as near
            if (!(gap >= _p.radius[i] + 2.0 * _setup.skin) || _wall_touch[w][i])
                _wall_mask[i] |= 1u << w;
        }
}

/// Contact forces in one pass over the owned particles. Particle i walks its incidence row in
/// partner-gid order: a pair whose partner came earlier in the pass was evaluated there and
/// left i's share in _pair_out; any other pair is evaluated now and leaves the partner's share.
/// Each pair is evaluated once, and i's contact sum is formed in the canonical order as it
/// goes, with the partner's share read back while still in cache. _p.force/_p.torque receive
/// the contact sums; accumulate() adds bonds, walls and body forces to them.
///
/// The loop works on raw pointers held in locals: a store through a member vector (or a byte
/// flag, which may alias anything) would otherwise make the compiler reload every base
/// pointer for the next contact.
template <class Model> void Simulation::contactLoop(const Model& model)
{
    const IndexPair* const pairs = _neighbors.pairs().data();
    const Incidence& inc = _neighbors.incidence();
    const std::uint32_t* const offset = inc.offset.data();
    const std::uint32_t* const entry = inc.entry.data();
    const Vec3* const x = _p.position.data();
    const Vec3* const v = _p.velocity.data();
    const Vec3* const w = _p.angular_velocity.data();
    const double* const radius = _p.radius.data();
    // An empty vector may still hand out its old buffer: test for emptiness, not null.
    const std::uint16_t* const cls = _class.empty() ? nullptr : _class.data();
    const physics::PairProperties* const class_props = _class_pair_props.data();
    const std::size_t nc = _class_count;
    Vec3* const hist = _pair_history.data();
    PairState* const state = _pair_active.data();
    ForceTorque* const out = _pair_out.data();
    std::array<double, 2>* const energy = _pair_energy.data();
    const bool in_order = _pairs_in_order;
    const double dt = _setup.dt;
    const std::size_t n_owned = _p.n_owned;
    // local tallies: kept in registers rather than re-read from members for every contact
    double elastic = _contact_elastic, dissipated = _dissipated;

    // Evaluates pair k: when apart, clears its state (only a pair that touched at the last
    // step or carries history over a rebuild has any); in contact, updates its history, state
    // and energies (added to the tallies when the pairs are met in pair order) and hands the
    // result to use().
    // Particle a's values come in as arguments so that the in-order pass can load them once
    // for all of a's pairs (the stores of each contact could alias them otherwise).
    struct Side
    {
        Vec3 x, v, w;
        double radius;
        std::size_t props_row; ///< cls[a] * nc
    };
    const auto side = [&](std::uint32_t a) {
        return Side{x[a], v[a], w[a], radius[a], cls ? cls[a] * nc : 0};
    };
    const auto evaluate = [&](std::uint32_t k, const Side& sa, const auto& use)
    {
        const std::uint32_t a = pairs[k].a, b = pairs[k].b;
        const Vec3 d = x[b] - sa.x;
        const double rsum = sa.radius + radius[b];
        const double dist2 = d.squaredNorm();
        if (dist2 >= rsum * rsum)
        {
            if (state[k] != PairState::kApart)
            {
                state[k] = PairState::kApart;
                hist[k].setZero();
                if (!in_order)
                    energy[k] = {0.0, 0.0};
            }
            return;
        }
        const double dist = std::sqrt(dist2);
        physics::ContactInput in;
        in.normal = d / dist;
        in.overlap = rsum - dist;
        in.arm_i = sa.radius - 0.5 * in.overlap;
        in.arm_j = radius[b] - 0.5 * in.overlap;
        in.omega_i = sa.w;
        in.omega_j = w[b];
        in.rel_velocity = relativeContactVelocity(sa.v, in.omega_i, in.arm_i, v[b], in.omega_j,
                                                  in.arm_j, in.normal);
        in.dt = dt;
        const physics::ContactResult r =
            cls ? model.evaluate(class_props[sa.props_row + cls[b]], in, hist[k])
                : model.evaluate(pairProperties(a, b), in, hist[k]);
        state[k] = PairState::kTouching;
        hist[k] = r.tangential_disp;
        if (in_order)
        {
            if (a < n_owned) // counted by the owner of a
            {
                elastic += r.elastic_energy;
                dissipated += r.dissipated;
            }
        }
        else
            energy[k] = {r.elastic_energy, r.dissipated};
        use(r);
    };

    if (in_order)
    {
        // A row lists the pairs where i is b (partner gid lower) before those where i is a.
        // With the pass in gid order, the first kind are the pairs of partners visited
        // earlier, met in increasing partner gid order as the pass goes, and the second kind
        // are exactly i's own pairs [_pair_first[i], _pair_first[i + 1]) in order. So adding
        // each contact's share straight onto the partner's running sum (zero at the start)
        // sums every row in the canonical order, with no row to decode and no share to store
        // and read back. _pair_out keeps only the partner's force, for pairProbe().
        // Ghosts take part in the pass (in gid order) for their pairs with owned partners;
        // their own sums are not kept.
        const std::uint32_t* const first = _pair_first.data();
        Vec3* const force = _p.force.data();
        Vec3* const torque = _p.torque.data();
        std::fill(force, force + n_owned, Vec3::Zero());
        std::fill(torque, torque + n_owned, Vec3::Zero());
        for (const std::uint32_t i : _pass_order)
        {
            // No pair of its own: its sum is complete (partners added theirs) and stays put.
            // Most held particles are so; skipping them spares loading their state.
            if (first[i] == first[i + 1])
                continue;
            const bool owned = i < n_owned;
            Vec3 f = owned ? force[i] : Vec3::Zero(), t = owned ? torque[i] : Vec3::Zero();
            const Side si = side(i);
            for (std::uint32_t k = first[i]; k < first[i + 1]; ++k)
                evaluate(k, si,
                         [&](const physics::ContactResult& r)
                         {
                             f += r.force;
                             t += r.torque_i;
                             out[k].force = Vec3(-r.force);
                             const std::uint32_t b = pairs[k].b;
                             if (b < n_owned) // a ghost's share is not summed
                             {
                                 force[b] += Vec3(-r.force);
                                 torque[b] += r.torque_j;
                             }
                         });
            if (owned)
            {
                force[i] = f;
                torque[i] = t;
            }
        }
    }
    else
        for (std::size_t i = 0; i < n_owned; ++i)
        {
            Vec3 f = Vec3::Zero(), t = Vec3::Zero();
            for (std::uint32_t e = offset[i]; e < offset[i + 1]; ++e)
            {
                const std::uint32_t k = entry[e] >> 1;
                const bool is_b = entry[e] & 1u;
                const std::uint32_t j = is_b ? pairs[k].a : pairs[k].b;
                if (j < i) // owned and already passed: i's share is waiting
                {
                    if (state[k] == PairState::kTouching)
                    {
                        f += out[k].force;
                        t += out[k].torque;
                    }
                    continue;
                }
                evaluate(k, side(pairs[k].a),
                         [&](const physics::ContactResult& r)
                         {
                             if (is_b)
                             {
                                 f += Vec3(-r.force);
                                 t += r.torque_j;
                                 out[k] = {r.force, r.torque_i};
                             }
                             else
                             {
                                 f += r.force;
                                 t += r.torque_i;
                                 out[k] = {Vec3(-r.force), r.torque_j};
                             }
                         });
            }
            _p.force[i] = f;
            _p.torque[i] = t;
        }
    // (The neighbour list holds no pair of two ghosts: those act on no owned particle.)
    _contact_elastic = elastic;
    _dissipated = dissipated;
    // Energy tallies in pair order (already added when the pass met the pairs in that order);
    // pairs apart hold zeros, which leave a sum that started at +0 bit-for-bit unchanged. A
    // pair is counted on the rank that owns its particle a, so that ranks do not count twice.
    for (std::size_t k = 0; k < _pair_energy.size(); ++k)
        if (pairs[k].a < n_owned)
        {
            _contact_elastic += _pair_energy[k][0];
            _dissipated += _pair_energy[k][1];
        }
}

template <class Model> void Simulation::bondLoop(const Model& model)
{
    if (_active_bonds_stale)
        collectActiveBonds();
    for (const std::uint32_t k : _active_bonds)
    {
        if (_bonds.state[k] != BondBreakMode::kIntact)
            continue;
        const std::size_t a = _bonds.a[k], b = _bonds.b[k];
        const Vec3 d = _p.position[b] - _p.position[a];
        physics::BondInput in;
        in.distance = d.norm();
        in.normal = d / in.distance;
        const double share = _p.radius[a] / (_p.radius[a] + _p.radius[b]);
        in.arm_a = in.distance * share;
        in.arm_b = in.distance - in.arm_a;
        in.rel_velocity =
            relativeContactVelocity(_p.velocity[a], _p.angular_velocity[a], in.arm_a,
                                    _p.velocity[b], _p.angular_velocity[b], in.arm_b, in.normal);
        in.rel_omega = _p.angular_velocity[b] - _p.angular_velocity[a];
        in.mean_spin = 0.5 * (_p.angular_velocity[a] + _p.angular_velocity[b]);
        // A bond formed in this step is stress-free at the current (post-drift) positions:
        // the motion of the step that led there must not load it.
        in.dt = _bonds.formed_time[k] == _time ? 0.0 : _setup.dt;
        const physics::BondParams bp{_bonds.normal_stiffness[k], _bonds.shear_stiffness[k],
                                     _bonds.sigma_crit[k],       _bonds.tau_crit[k],
                                     _bonds.disk_radius[k],      _bonds.max_distance[k],
                                     _bonds.fracture_energy[k]};
        const physics::BondState old{_bonds.normal_force[k], _bonds.shear_force[k],
                                     _bonds.twist_moment[k], _bonds.bend_moment[k],
                                     _bonds.normal_ref[k],   _bonds.dissipated[k]};
        const physics::BondResult r = model.evaluate(bp, _setup.bonding.switches, in, old);
        _bonds.normal_force[k] = r.state.normal_force;
        _bonds.shear_force[k] = r.state.shear_force;
        _bonds.twist_moment[k] = r.state.twist_moment;
        _bonds.bend_moment[k] = r.state.bend_moment;
        _bonds.normal_ref[k] = r.state.normal_ref;
        _bonds.sigma_max[k] = r.sigma_max;
        _bonds.tau_max[k] = r.tau_max;
        _bonds.dissipated[k] = r.state.dissipated;
        if (a < _p.n_owned)
            _dissipated += r.dissipated_step;
        if (r.mode != BondBreakMode::kIntact)
        {
            // A broken bond stops acting at once; its stored elastic energy is the fracture
            // energy of this bond and counts as dissipated.
            _bonds.state[k] = r.mode;
            if (!_bonds_in_order)
            {
                _bond_slot[_bond_slot_a[k]] = ForceTorque{};
                _bond_slot[_bond_slot_b[k]] = ForceTorque{};
            }
            if (a < _p.n_owned) // counted once, by the owner of a
            {
                _dissipated += r.elastic_energy;
                ++_broken_total;
                _events.push_back({_time, 0.5 * (_p.position[a] + _p.position[b]), _bonds.gid_a[k],
                                   _bonds.gid_b[k], r.mode, r.sigma_max, r.tau_max});
            }
            continue;
        }
        if (_bonds_in_order)
        {
            // in row order onto the contact sums (ghosts' shares are not summed)
            if (a < _p.n_owned)
            {
                _p.force[a] += r.force_a;
                _p.torque[a] += r.torque_a;
            }
            if (b < _p.n_owned)
            {
                _p.force[b] += Vec3(-r.force_a);
                _p.torque[b] += r.torque_b;
            }
        }
        else
        {
            _bond_slot[_bond_slot_a[k]] = {r.force_a, r.torque_a};
            _bond_slot[_bond_slot_b[k]] = {-r.force_a, r.torque_b};
        }
        if (a < _p.n_owned)
            _bond_elastic += r.elastic_energy;
    }
}

template <class Model>
void Simulation::wallContacts(const Model& model, std::size_t i, Vec3& f, Vec3& t)
{
    _wall_force[i].setZero();
    const std::uint32_t near = _wall_mask[i];
    if (near == 0)
        return;
    for (std::size_t w = 0; w < _setup.walls.size(); ++w)
    {
        if (!(near >> (w & 31u) & 1u))
            continue;
        const PlaneWall& wall = _setup.walls[w];
        const double gap = (_p.position[i] - _wall_point_now[w]).dot(wall.normal);
        const double overlap = _p.radius[i] - gap;
        if (overlap <= 0.0)
        {
            if (_wall_touch[w][i])
            {
                _wall_touch[w][i] = 0;
                _wall_history[w][i].setZero();
            }
            continue;
        }
        _wall_touch[w][i] = 1;
        Vec3& hist = _wall_history[w][i];
        physics::ContactInput in;
        in.normal = -wall.normal; // from the particle into the wall
        in.overlap = overlap;
        in.arm_i = gap;
        in.arm_j = 0.0;
        in.omega_i = _p.angular_velocity[i];
        in.omega_j = Vec3::Zero();
        in.rel_velocity = relativeContactVelocity(_p.velocity[i], in.omega_i, in.arm_i,
                                                  wall.velocity, Vec3::Zero(), 0.0, in.normal);
        in.dt = _setup.dt;
        physics::PairProperties pp;
        if (!_class.empty())
            pp = _class_wall_props[_class[i] * _setup.walls.size() + w];
        else
        {
            pp.eff_radius = _p.radius[i];
            pp.eff_mass = _p.mass[i];
            pp.eff_youngs = 1.0 / (_normal_compliance[i] + _wall_normal_compliance[w]);
            pp.eff_shear = 1.0 / (_shear_compliance[i] + _wall_shear_compliance[w]);
            const std::size_t nm = _setup.interactions.materials();
            const PairCoefficients& c = _coefficients[pairKey(_p.material[i], wall.material, nm)];
            applyCoefficients(pp, c);
        }
        const physics::ContactResult r = model.evaluate(pp, in, hist);
        hist = r.tangential_disp;
        f += r.force;
        t += r.torque_i;
        _wall_force[i] += r.force;
        _contact_elastic += r.elastic_energy;
        _dissipated += r.dissipated;
        _external_work += r.force.dot(wall.velocity) * _setup.dt; // work of the wall on i
    }
}

template <class Model> void Simulation::accumulate(const Model& model)
{
    const double alpha = _setup.local_damping;
    for (std::size_t i = 0; i < _p.n_owned; ++i)
    {
        // The contact sums from contactLoop(), then bonds (rows in partner-gid order; broken
        // bonds hold zeros, which leave the sum bit-for-bit unchanged; already added by
        // bondLoop() when in order), then walls.
        const std::uint8_t motion = _p.motion[i];
        if (motion & kRetired)
            continue; // nothing acts on it (no pairs, no bonds) and it does not move
        Vec3 f = _p.force[i], t = _p.torque[i];
        // Most held particles have no interaction at all (only those bonded to or touching
        // released ones): their sums are zero and nothing below changes.
        if ((motion & kHeld) && _bonds_in_order && f.isZero(0.0) && t.isZero(0.0))
            continue;
        if (!_bond_incidence.offset.empty() && !_bonds_in_order)
            for (std::uint32_t e = _bond_incidence.offset[i]; e < _bond_incidence.offset[i + 1];
                 ++e)
            {
                f += _bond_slot[e].force;
                t += _bond_slot[e].torque;
            }
        if (meetsSurroundings(motion))
        {
            wallContacts(model, i, f, t);
            BodyContacts::Tally tally;
            _body_contacts.forEachNearBody(
                i,
                [&](std::size_t b)
                {
                    _body_contacts.particle(
                        model, _bodies, b, _p, i, _setup.dt,
                        [&](std::size_t body) { return bodyProperties(i, body); }, f, t, tally);
                });
            _contact_elastic += tally.elastic;
            _dissipated += tally.dissipated;
            _external_work += tally.work;
        }
        const Vec3 load = _p.external_force[i] + _time * _p.external_force_rate[i];
        const Vec3& v = _p.velocity[i];
        const Vec3& w = _p.angular_velocity[i];
        if (motion & kPrescribedTranslation)
            _external_work -= f.dot(v) * _setup.dt;
        else
        {
            f += _p.mass[i] * _setup.gravity + load;
            _external_work += load.dot(v) * _setup.dt;
            if (_setup.effects.air_drag.enabled() && meetsSurroundings(motion))
            {
                const Vec3 drag = _setup.effects.air_drag.force(_p.radius[i], _p.position[i], v);
                f += drag;
                _external_work += drag.dot(v) * _setup.dt; // the air's work on the particle
            }
        }
        if (motion & kPrescribedRotation)
            _external_work -= t.dot(w) * _setup.dt;
        if (alpha > 0.0)
        {
            // Potyondy & Cundall (2004) local damping: each force and torque component loses
            // alpha |F| opposing the velocity component; the work is dissipated.
            for (int c = 0; c < 3; ++c)
            {
                const double df =
                    alpha * std::abs(f[c]) * (v[c] > 0 ? 1.0 : (v[c] < 0 ? -1.0 : 0.0));
                const double dt_ =
                    alpha * std::abs(t[c]) * (w[c] > 0 ? 1.0 : (w[c] < 0 ? -1.0 : 0.0));
                f[c] -= df;
                t[c] -= dt_;
                _dissipated += (df * v[c] + dt_ * w[c]) * _setup.dt;
            }
        }
        _p.force[i] = f;
        _p.torque[i] = t;
    }
}

EnergyReport Simulation::energies() const
{
    EnergyReport e;
    for (std::size_t i = 0; i < _p.n_owned; ++i)
    {
        e.kinetic_translational += 0.5 * _p.mass[i] * _p.velocity[i].squaredNorm();
        e.kinetic_rotational += 0.5 * _p.inertia[i] * _p.angular_velocity[i].squaredNorm();
        e.potential -= _p.mass[i] * _setup.gravity.dot(_p.position[i]);
    }
    e.contact_elastic = _contact_elastic;
    e.bond_elastic = _bond_elastic;
    e.dissipated = _dissipated;
    e.external_work = _external_work;
    return e;
}

std::size_t Simulation::activeContacts() const
{
    const auto& pairs = _neighbors.pairs();
    std::size_t n = 0;
    for (std::size_t k = 0; k < pairs.size(); ++k)
        n += _pair_active[k] == PairState::kTouching && pairs[k].a < _p.n_owned;
    return n;
}

BondCounts Simulation::bondCounts() const
{
    BondCounts c;
    for (std::size_t k = 0; k < _bonds.size(); ++k)
    {
        if (_bonds.a[k] >= _p.n_owned) // also kNoParticle
            continue;
        switch (_bonds.state[k])
        {
        case BondBreakMode::kIntact:
            ++c.intact;
            break;
        case BondBreakMode::kTensile:
            ++c.tensile;
            break;
        case BondBreakMode::kShear:
            ++c.shear;
            break;
        case BondBreakMode::kSeparation:
            ++c.separation;
            break;
        case BondBreakMode::kDischarged:
            ++c.discharged;
            break;
        }
    }
    return c;
}

std::vector<BondBreakEvent> Simulation::takeBreakEvents()
{
    std::vector<BondBreakEvent> out;
    out.swap(_events);
    return out;
}

TimeStepReport Simulation::timeStepReport() const
{
    TimeStepReport rep{INFINITY, INFINITY};
    const std::size_t nm = _setup.interactions.materials();
    std::vector<double> stiffest(nm, 0.0); // largest override E* of any pair of each material
    for (std::size_t a = 0; a < nm; ++a)
        for (std::size_t b = 0; b < nm; ++b)
            stiffest[a] = std::max(stiffest[a], _coefficients[pairKey(a, b, nm)].eff_youngs);
    for (std::size_t i = 0; i < _p.n_owned; ++i)
    {
        const double r = _p.radius[i];
        const double rho = _p.mass[i] / (4.0 / 3.0 * std::numbers::pi * r * r * r);
        rep.rayleigh =
            std::min(rep.rayleigh,
                     physics::rayleighTimeStep(r, rho, _p.youngs_modulus[i], _p.poisson_ratio[i]));
        // A pair override E* is what a particle of modulus E* (1 - nu^2) gives against a rigid
        // partner: the particle's step is at most that modulus's Rayleigh step.
        if (const double e = stiffest[_p.material[i]]; e > 0)
        {
            const double nu = _p.poisson_ratio[i];
            rep.rayleigh =
                std::min(rep.rayleigh, physics::rayleighTimeStep(r, rho, e * (1 - nu * nu), nu));
        }
    }
    // Per-particle stiffness sums of the bonds (existing ones, or those that would form).
    std::vector<double> k_trans(_p.size(), 0.0), k_rot(_p.size(), 0.0);
    auto add = [&](std::size_t a, std::size_t b, double sn, double st, double rb)
    {
        const double area = std::numbers::pi * rb * rb;
        const double polar = 0.5 * area * rb * rb;
        const double d = (_p.position[b] - _p.position[a]).norm();
        const double arm_a = d * _p.radius[a] / (_p.radius[a] + _p.radius[b]);
        const double arm_b = d - arm_a;
        const double kt = std::max(sn, st) * area;
        const double kr = std::max(sn * 0.5 * polar, st * polar);
        k_trans[a] += kt;
        k_trans[b] += kt;
        k_rot[a] += kr + st * area * arm_a * arm_a;
        k_rot[b] += kr + st * area * arm_b * arm_b;
    };
    if (_bonds_formed)
    {
        for (std::size_t k = 0; k < _bonds.size(); ++k)
            if (_bonds.state[k] == BondBreakMode::kIntact)
                add(_bonds.a[k], _bonds.b[k], _bonds.normal_stiffness[k], _bonds.shear_stiffness[k],
                    _bonds.disk_radius[k]);
    }
    else if (_setup.bonding.enabled)
    {
        for (const IndexPair& pr : bondCandidates())
        {
            const auto& bp = *_setup.bonding.params.get(_p.material[pr.a], _p.material[pr.b]);
            add(pr.a, pr.b, bp.normal_stiffness, bp.shear_stiffness, bp.disk_radius);
        }
    }
    rep.bond = INFINITY;
    for (std::size_t i = 0; i < _p.n_owned; ++i)
        rep.bond = std::min({rep.bond, physics::springTimeStep(k_trans[i], _p.mass[i]),
                             physics::springTimeStep(k_rot[i], _p.inertia[i])});
    return rep;
}

std::size_t Simulation::previewBondCount() const
{
    if (_bonds_formed)
        return bondCounts().intact;
    if (!_setup.bonding.enabled)
        return 0;
    const auto pairs = bondCandidates();
    return static_cast<std::size_t>(std::count_if(
        pairs.begin(), pairs.end(), [&](const IndexPair& pr) { return pr.a < _p.n_owned; }));
}

std::optional<std::size_t> Simulation::localIndex(GlobalId id) const
{
    const auto it = _index_of.find(id);
    if (it == _index_of.end())
        return std::nullopt;
    return it->second;
}

std::optional<PairProbe> Simulation::pairProbe(GlobalId ga, GlobalId gb) const
{
    const auto ia = localIndex(std::min(ga, gb)), ib = localIndex(std::max(ga, gb));
    if (!ia || !ib)
        return std::nullopt;
    PairProbe probe;
    const Vec3 d = _p.position[*ib] - _p.position[*ia];
    const double dist = d.norm();
    probe.overlap = _p.radius[*ia] + _p.radius[*ib] - dist;
    const auto& inc = _neighbors.incidence();
    for (std::uint32_t e = inc.offset[*ia]; e < inc.offset[*ia + 1]; ++e)
    {
        const std::uint32_t k = inc.entry[e] >> 1;
        if (_neighbors.pairs()[k].b == *ib && _pair_active[k] == PairState::kTouching)
        {
            // _pair_out holds the share of the higher-index particle of the pair
            probe.force = *ia > *ib ? _pair_out[k].force : Vec3(-_pair_out[k].force);
            probe.normal_force = -probe.force.dot(d / dist);
        }
    }
    return probe;
}

std::optional<std::size_t> Simulation::bondIndex(GlobalId ga, GlobalId gb) const
{
    // By gids, so that a broken bond whose partner left the ghost range is found too.
    const std::pair key(std::min(ga, gb), std::max(ga, gb));
    const auto at = [&](std::size_t k) { return std::pair(_bonds.gid_a[k], _bonds.gid_b[k]); };
    if (_bonds_in_order)
    {
        std::size_t lo = 0, hi = _bonds.size(); // binary search for the first bond >= key
        while (lo < hi)
        {
            const std::size_t mid = lo + (hi - lo) / 2;
            if (at(mid) < key)
                lo = mid + 1;
            else
                hi = mid;
        }
        return lo < _bonds.size() && at(lo) == key ? std::optional(lo) : std::nullopt;
    }
    for (std::size_t k = 0; k < _bonds.size(); ++k)
        if (at(k) == key)
            return k;
    return std::nullopt;
}

} // namespace stalkdem
