#pragma once
/// \file
/// The time loop of one rank: velocity Verlet around contact, bond and wall forces. One step
/// reads top to bottom in Simulation::step(). Forces on a particle are summed in a canonical
/// order (contacts by partner gid, then bonds by partner gid, then walls by index, then body
/// forces), so the result does not depend on how particles are distributed or listed.

#include "neighbor/neighbor_list.hpp"
#include "sim/setup.hpp"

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
    double overlap = 0;      ///< m, r_a + r_b - d (negative when apart)
    double normal_force = 0; ///< N, repulsive > 0
    Vec3 force = Vec3::Zero(); ///< N, contact force on the lower-gid particle
};

class Simulation
{
  public:
    explicit Simulation(Setup setup);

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
    std::size_t activeContacts() const;
    std::size_t brokenBonds() const { return _broken_total; }

    /// Bond-break events since the last call.
    std::vector<BondBreakEvent> takeBreakEvents();

    /// Critical time steps for the current particles and bonds (or, before bond formation,
    /// the bonds that would form from the current positions).
    TimeStepReport timeStepReport() const;

    /// Number of bonds that would form from the current positions (for `check`).
    std::size_t previewBondCount() const;

    std::optional<std::size_t> localIndex(GlobalId id) const;
    std::optional<PairProbe> pairProbe(GlobalId a, GlobalId b) const;
    std::optional<std::size_t> bondIndex(GlobalId a, GlobalId b) const;
    /// Total force of all walls on particle i from the last evaluation.
    Vec3 wallForce(std::size_t i) const { return _wall_force[i]; }

  private:
    void kick(double half_dt);
    void drift();
    void updateNeighbors();
    void formBonds();
    std::vector<IndexPair> bondCandidates() const;
    void computeForces();
    template <class Model> void contactLoop(const Model& model);
    template <class Model> void bondLoop(const Model& model);
    void wallContacts(std::size_t i, Vec3& f, Vec3& t);
    void accumulate();
    physics::PairProperties pairProperties(std::size_t a, std::size_t b) const;
    void remapHistory(const std::vector<IndexPair>& old_pairs, const std::vector<Vec3>& old_hist);
    void rebuildBondIncidence();

    Setup _setup;
    ParticleStore& _p;
    BondStore _bonds;
    NeighborList _neighbors;
    Incidence _bond_incidence;
    std::unordered_map<GlobalId, std::size_t> _index_of;

    // per-particle compliances (1 - nu^2)/E and (2 - nu)/G, derived once
    std::vector<double> _normal_compliance, _shear_compliance;
    // per-interaction results, indexed like _neighbors.pairs() / _bonds
    std::vector<Vec3> _pair_force, _pair_torque_a, _pair_torque_b, _pair_history;
    std::vector<std::uint8_t> _pair_active;
    std::vector<Vec3> _bond_force, _bond_torque_a, _bond_torque_b;
    // wall contact history per (wall, particle)
    std::vector<std::vector<Vec3>> _wall_history;
    std::vector<Vec3> _wall_force;
    // derived per material pair
    std::vector<double> _beta;

    std::vector<BondBreakEvent> _events;
    std::size_t _broken_total = 0;
    bool _bonds_formed = false;
    double _time = 0.0;
    std::int64_t _step = 0;
    double _contact_elastic = 0, _bond_elastic = 0, _dissipated = 0, _external_work = 0;
};

} // namespace stalkdem
