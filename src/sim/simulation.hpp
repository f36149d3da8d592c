#pragma once
/// \file
/// The time loop of one rank: velocity Verlet around contact, bond and wall forces. One step
/// reads top to bottom in Simulation::step(). Forces on a particle are summed in a canonical
/// order (contacts by partner gid, then bonds by partner gid, then walls by index, then body
/// forces), so the result does not depend on how particles are distributed or listed.

#include "core/exact_sum.hpp"
#include "neighbor/neighbor_list.hpp"
#include "sim/body_contacts.hpp"
#include "sim/parallel_context.hpp"
#include "sim/setup.hpp"
#include "sim/state.hpp"

#include <array>
#include <cstdint>
#include <optional>
#include <unordered_map>
#include <vector>

namespace stalkdem
{

struct BondBreakEvent
{
    double time;
    Vec3 position; ///< m, midpoint of the two centres
    GlobalId a, b;
    BondBreakMode mode;
    double sigma_max, tau_max; ///< Pa, at breakage
};

/// Energy bookkeeping (J). With no damping, no slip and no external loads, kinetic +
/// potential + elastic is constant; in general total() - dissipated + external_work is.
struct EnergyReport
{
    double kinetic_translational = 0, kinetic_rotational = 0, potential = 0;
    double contact_elastic = 0, bond_elastic = 0;
    double dissipated = 0;    ///< cumulative: damping, friction slip, broken bonds, local damping
    double external_work = 0; ///< cumulative: work of prescribed motions, walls, applied loads
    double mechanical() const
    {
        return kinetic_translational + kinetic_rotational + potential + contact_elastic +
               bond_elastic;
    }
};

struct TimeStepReport
{
    double rayleigh = 0; ///< s, smallest Rayleigh step of any particle
    double bond = 0;     ///< s, Verlet stability limit of the stiffest bonded particle
    double critical() const { return std::min(rayleigh, bond); }
};

/// State of one particle pair as a probe sees it.
struct PairProbe
{
    double overlap = 0;        ///< m, r_a + r_b - d (negative when apart)
    double normal_force = 0;   ///< N, repulsive > 0
    Vec3 force = Vec3::Zero(); ///< N, contact force on the lower-gid particle
};

/// Bonds by state, counted once over all ranks: each rank counts the bonds whose particle a
/// (the lower gid) it owns.
struct BondCounts
{
    std::uint64_t intact = 0, tensile = 0, shear = 0, separation = 0;
    std::uint64_t discharged = 0; ///< intact when a particle was retired (kDischarged)
    std::uint64_t total() const { return intact + tensile + shear + separation + discharged; }
};

/// What the feed, the outflow and the crossing monitors report for this rank's particles.
struct ZoneReport
{
    std::uint64_t held = 0, retired = 0; ///< particles
    ExactSum held_mass, retired_mass;    ///< kg (exact: the same bits on any rank count)
    struct Monitor
    {
        /// s: first time a particle of this rank was past the plane (infinity: none yet)
        double first_time = 0;
        std::uint64_t past = 0; ///< particles past the plane now
        ExactSum past_mass;     ///< kg
    };
    std::vector<Monitor> monitors; ///< in deck order
    double first_retired = 0;      ///< s, infinity: none yet
};

/// On one rank (no context) the simulation holds every particle. With a ParallelContext it
/// holds the particles of its cells, sorted by gid, then ghost copies of the particles of
/// other ranks within interaction range; at every neighbour rebuild particles migrate to the
/// rank that owns their cell, carrying their bonds and contact springs. Every interaction
/// with an owned particle is evaluated on each rank that owns one of its particles, from the
/// same inputs, and each particle sums its forces in the canonical order, so the state after
/// any number of steps does not depend on the rank count. Tallies (energies, counts, break
/// events) are counted on the rank that owns an interaction's particle a, and the queries
/// below report this rank's share: the driver reduces them over the ranks.
class Simulation
{
  public:
    /// `context` (not owned, must outlive the simulation) distributes the particles over
    /// ranks; without it every particle is local. Every rank builds the same `setup`.
    explicit Simulation(Setup setup, ParallelContext* context = nullptr);

    /// One velocity-Verlet step: half kick, drift, neighbours, bonds, forces, half kick.
    void step();

    double time() const { return _time; }
    double dt() const { return _setup.dt; }
    std::int64_t stepCount() const { return _step; }
    const ParticleStore& particles() const { return _p; }
    const BondStore& bonds() const { return _bonds; }
    const Setup& setup() const { return _setup; }
    EnergyReport energies() const;
    std::size_t neighborBuilds() const { return _neighbors.builds(); }
    /// Candidate contact pairs of the last neighbour build (local indices, gid a < gid b).
    const std::vector<IndexPair>& neighborPairs() const { return _neighbors.pairs(); }
    /// Contacts touching at the last evaluation (counted where particle a is owned).
    std::size_t activeContacts() const;
    /// Bonds broken so far (counted where particle a is owned).
    std::size_t brokenBonds() const { return _broken_total; }
    BondCounts bondCounts() const;
    /// The communication context, or nullptr on one rank.
    ParallelContext* context() const { return _ctx; }
    /// The box and interaction range the decomposition cuts (see DomainSpec).
    const DomainSpec& domain() const { return _domain; }

    /// Feed, outflow and crossing monitors (this rank's share; first times are minima).
    ZoneReport zones() const;
    /// First time a particle of this rank was past monitor k (infinity: not yet); cheap.
    double firstPast(std::size_t k) const { return _first_past[k]; }

    /// Bond-break events since the last call.
    std::vector<BondBreakEvent> takeBreakEvents();

    /// Critical time steps for the current particles and bonds (or, before bond formation,
    /// the bonds that would form from the current positions).
    TimeStepReport timeStepReport() const;

    /// Number of bonds that would form from the current positions (for `check`).
    std::size_t previewBondCount() const;

    /// The evolving state, keyed by global ids (what a checkpoint holds).
    SimulationState state() const;
    /// Continues from `s`, which must come from a run of the same deck: the same particle ids.
    /// With a context, collective, and every rank passes the whole state. Throws
    /// std::invalid_argument naming what does not match (a missing particle, a bond whose
    /// particles are unknown, the body count), std::runtime_error for a bond whose particles
    /// are too far apart to be held on one rank.
    void restore(const SimulationState& s);

    /// Local index of a particle (owned: < particles().n_owned, or a ghost), if present.
    std::optional<std::size_t> localIndex(GlobalId id) const;
    std::optional<PairProbe> pairProbe(GlobalId a, GlobalId b) const;
    std::optional<std::size_t> bondIndex(GlobalId a, GlobalId b) const;
    /// Rigid bodies (triangle meshes): poses, pivot state, loads of the last evaluation.
    const mesh::BodySystem& bodies() const { return _bodies; }
    /// Particle-body contacts at the last evaluation.
    std::size_t bodyContacts() const { return _body_contacts.touching(); }
    /// Total force of all walls on particle i from the last evaluation.
    Vec3 wallForce(std::size_t i) const { return _wall_force[i]; }

  private:
    void kick(double half_dt);
    DomainSpec domainSpec() const;
    std::vector<std::int64_t> particleWork() const;
    /// particleWork() scaled so that it sums to the measured force time per step (ns).
    std::vector<std::int64_t> particleCost() const;
    /// Redistributes (migration, ghosts, maybe a repartition) and restarts the timing.
    void redistribute();
    /// Takes over the particles, bonds and springs of a redistribution.
    void adopt(Distribution d);
    /// Sets the pair, wall and body springs of `s` (after the neighbour list is built).
    void applySprings(const SimulationState& s);
    void rebuildIndex();
    void drift();
    void updateNeighbors();
    void formBonds();
    void applyBondEffects(const IndexPair& pr, physics::BondParams& bp) const;
    bool bondEvaluated(std::size_t k) const;
    /// Releases held particles past the feed plane, retires particles past the outflow plane
    /// and notes first crossings of the monitors (owned particles, after the drift).
    void updateZones();
    /// The bonds the bond loop evaluates: not between two held particles nor with a retired
    /// one, in increasing index order.
    void collectActiveBonds();
    std::vector<IndexPair> bondCandidates() const;
    void computeForces();
    /// Kept out of line and flattened: the kernel and the kinematics are inlined into the pair
    /// loop (the compiler would otherwise call the large kernel out of line per contact).
    template <class Model> [[gnu::noinline, gnu::flatten]] void contactLoop(const Model& model);
    /// Out of line and flattened like contactLoop().
    template <class Model> [[gnu::noinline, gnu::flatten]] void bondLoop(const Model& model);
    template <class Model> void wallContacts(const Model& model, std::size_t i, Vec3& f, Vec3& t);
    template <class Model> void accumulate(const Model& model);
    physics::PairProperties bodyProperties(std::size_t i, std::size_t b) const;
    physics::PairProperties pairProperties(std::size_t a, std::size_t b) const;
    void buildPropertyClasses();
    void deriveCompliances();
    void remapHistory(const std::vector<IndexPair>& old_pairs, const std::vector<Vec3>& old_hist);
    void rebuildBondIncidence();

    /// Force and torque of one interaction on one of its two particles.
    struct ForceTorque
    {
        Vec3 force = Vec3::Zero();
        Vec3 torque = Vec3::Zero();
    };
    /// Interaction coefficients of one material pair, flattened from the optional tables once
    /// so that the pair loop does no table lookup.
    struct PairCoefficients
    {
        double beta = 0, friction = 0, rolling_friction = 0;
        double eff_youngs = 0, eff_shear = 0; ///< Pa; > 0 replaces E*, G* of the materials
    };
    /// The pair's damping, friction and rolling friction, and its [[interactions]] E* and G*
    /// where the row overrides the materials' ones.
    static void applyCoefficients(physics::PairProperties& pp, const PairCoefficients& c)
    {
        pp.beta = c.beta;
        pp.friction = c.friction;
        pp.rolling_friction = c.rolling_friction;
        if (c.eff_youngs > 0)
            pp.eff_youngs = c.eff_youngs;
        if (c.eff_shear > 0)
            pp.eff_shear = c.eff_shear;
    }

    Setup _setup;
    ParticleStore& _p;
    ParallelContext* _ctx = nullptr;
    DomainSpec _domain;
    /// Wall time of the force evaluations since the last redistribution (with a context).
    double _force_seconds = 0;
    std::int64_t _force_steps = 0;
    std::vector<GlobalId> _all_gids; ///< sorted, every particle of the deck (with a context)
    BondStore _bonds;
    NeighborList _neighbors;
    Incidence _bond_incidence;
    std::unordered_map<GlobalId, std::size_t> _index_of;

    // per-particle compliances (1 - nu^2)/E and (2 - nu)/G, derived once
    std::vector<double> _normal_compliance, _shear_compliance;
    // per-interaction state, indexed like _neighbors.pairs() / _bonds
    std::vector<Vec3> _pair_history;
    /// Contact state of pair k. Not a plain byte: a store through a character type may alias
    /// anything and would force the pair loop to reload all its pointers.
    enum class PairState : std::uint8_t
    {
        kApart = 0,    ///< apart at the last evaluation, no history
        kTouching = 1, ///< in contact at the last evaluation
        kCarried = 2,  ///< history carried over a rebuild, not evaluated yet
    };
    std::vector<PairState> _pair_active;
    /// Contact k's force and torque on the higher-index particle of the pair, kept from the
    /// evaluation at the lower-index particle until the higher one sums it (valid where
    /// _pair_active[k] == kTouching). With the pairs in order, the shares go straight onto the
    /// partner's sum and only the force is kept here, for pairProbe().
    std::vector<ForceTorque> _pair_out;
    /// Contact k's elastic energy and dissipation of this step (zero when apart), summed in
    /// pair order after the force pass so that the tallies do not depend on evaluation order.
    /// Not needed (empty) while the gids increase with the local index: the pass then
    /// evaluates the pairs in pair order and adds the energies as it goes.
    std::vector<std::array<double, 2>> _pair_energy;
    bool _pairs_in_order = false;
    /// Pairs are sorted by a: pairs [_pair_first[i], _pair_first[i + 1]) have a == i.
    std::vector<std::uint32_t> _pair_first;
    /// With _pairs_in_order: every local particle (owned and ghost) in gid order, the order
    /// the in-order pass visits them in (the owned and the ghosts are each sorted by gid).
    std::vector<std::uint32_t> _pass_order;
    // Bond results are written straight into the bond incidence rows: entry e of particle i's
    // row (in partner-gid order) holds that bond's force and torque on i, so the force sum is
    // one sequential sweep in the canonical order. _bond_slot_a[k] / _bond_slot_b[k] are the
    // entries of bond k in the rows of its particles a and b; broken bonds hold zeros. Unused
    // while _bonds_in_order (set by rebuildBondIncidence(), which must run again whenever the
    // local order changes): bondLoop() then adds the bonds onto the contact sums directly.
    std::vector<ForceTorque> _bond_slot;
    bool _bonds_in_order = false;
    std::vector<std::uint32_t> _bond_slot_a, _bond_slot_b;
    // wall contact history per (wall, particle)
    std::vector<std::vector<Vec3>> _wall_history;
    std::vector<Vec3> _wall_force;
    // per wall: compliances (1 - nu^2)/E and (2 - nu)/G, and the current point of the plane
    std::vector<double> _wall_normal_compliance, _wall_shear_compliance;
    std::vector<Vec3> _wall_point_now;
    // derived per material pair, indexed [a * materials + b]
    std::vector<PairCoefficients> _coefficients;
    // Particles with equal constant properties (material, radius, mass, compliances) form a
    // class; with few classes, the effective pair properties of every class pair and every
    // (class, wall) are computed once, by the same formulas as pairProperties(), so contacts
    // read them instead of doing the mixing divisions. Empty when there are too many classes.
    // Like the compliances, they are read from the particles at construction.
    std::vector<std::uint16_t> _class;
    std::size_t _class_count = 0;
    std::vector<physics::PairProperties> _class_pair_props, _class_wall_props;
    // per (wall, particle): 1 while the particle touches the wall (its history may be non-zero)
    std::vector<std::vector<std::uint8_t>> _wall_touch;
    /// Per owned particle, bit w set when wall w may touch it (a Verlet list for the walls):
    /// set where the gap was below r + 2 skin at the last build, or the particle touched. The
    /// masks are rebuilt with the neighbour list and whenever a wall has moved more than skin/2
    /// since; in between a particle moves at most skin (skin/2 since the neighbour build, at
    /// most skin/2 before), so an unmarked wall cannot touch. All bits are set with more than
    /// 32 walls.
    std::vector<std::uint32_t> _wall_mask;
    std::vector<Vec3> _wall_point_at_mask;
    std::size_t _wall_mask_builds = 0; ///< neighbour build count at the last mask build
    void updateWallMasks();

    mesh::BodySystem _bodies;
    BodyContacts _body_contacts;
    /// per body: compliances (1 - nu^2)/E and (2 - nu)/G of its material
    std::vector<double> _body_normal_compliance, _body_shear_compliance;

    std::vector<std::uint32_t> _active_bonds;
    bool _active_bonds_stale = true;
    /// Per monitor, then the outflow: first time this rank saw a particle past the plane.
    std::vector<double> _first_past;
    std::vector<std::size_t> _pending_monitors; ///< scratch of updateZones()
    /// Owned particles within one skin of a zone plane at the last neighbour build; only they
    /// can cross one before the next build (updateZones()). `_zone_build` is the build they
    /// belong to (kNoZoneBuild: look at every particle in the next step).
    std::vector<std::uint32_t> _zone_near;
    static constexpr std::size_t kNoZoneBuild = static_cast<std::size_t>(-1);
    std::size_t _zone_build = kNoZoneBuild;

    std::vector<BondBreakEvent> _events;
    std::size_t _broken_total = 0;
    bool _bonds_formed = false;
    double _time = 0.0;
    std::int64_t _step = 0;
    double _contact_elastic = 0, _bond_elastic = 0, _dissipated = 0, _external_work = 0;
};

} // namespace stalkdem
