#pragma once
/// \file
/// Everything a Simulation is built from: particles, material-pair tables, walls, models and
/// numerical parameters. The deck parser fills it; tests may fill it directly.

#include "mesh_io/rigid_body.hpp"
#include "particles/bond_store.hpp"
#include "particles/particle_store.hpp"
#include "physics/bond/bond_models.hpp"
#include "physics/contact/contact_models.hpp"
#include "physics/effects/air_drag.hpp"
#include "physics/effects/effect_models.hpp"

#include <optional>
#include <string>
#include <vector>

namespace stalkdem
{

/// Bulk properties of one material (per particle copies live in ParticleStore so they can vary).
struct MaterialSpec
{
    std::string name;
    double youngs_modulus = 0;       ///< Pa
    double poisson_ratio = 0;        ///< -
    double density = 0;              ///< kg/m^3
    double contact_radius = 0;       ///< m, bonding search radius (0: use [bonding] value)
    double contact_radius_after = 0; ///< m, bond survival radius (0: use [bonding] value)
};

/// Interaction properties of one pair of materials (EDEM's "interactions" table).
struct Interaction
{
    double restitution = 0.5;      ///< coefficient of restitution e, (0, 1]
    double friction = 0.5;         ///< static friction mu_s
    double rolling_friction = 0.0; ///< rolling friction mu_r
    /// Pa; > 0: the Hertz-Mindlin E* and G* of this pair, replacing those the two materials'
    /// moduli give (e.g. stiff stalk-steel contacts with soft, bond-consistent stalk-stalk ones).
    double eff_youngs = 0.0, eff_shear = 0.0;
};

/// Symmetric table indexed by (material, material); entries are optional because a deck
/// need not define every pair (bonds form only where a row exists).
template <class T> class PairTable
{
  public:
    explicit PairTable(std::size_t n = 0) : _n(n), _v(n * n) {}
    void set(std::size_t i, std::size_t j, const T& t) { _v[i * _n + j] = _v[j * _n + i] = t; }
    const std::optional<T>& get(std::size_t i, std::size_t j) const { return _v[i * _n + j]; }
    std::size_t materials() const { return _n; }

  private:
    std::size_t _n;
    std::vector<std::optional<T>> _v;
};

/// Infinite plane wall with an outward normal pointing into the particle region; it may
/// translate at a constant velocity.
struct PlaneWall
{
    std::string name;
    Vec3 point = Vec3::Zero();
    Vec3 normal = Vec3::UnitZ();
    Vec3 velocity = Vec3::Zero(); ///< m/s
    int material = 0;
    double youngs_modulus = 0; ///< Pa
    double poisson_ratio = 0;
};

struct BondingSetup
{
    bool enabled = false;
    double time = 0.0; ///< s, bonds form at the first step with t >= time
    physics::BondSwitches switches;
    PairTable<physics::BondParams> params; ///< max_distance is filled per bond
};

/// An oriented plane: the positive side is where `normal` points.
struct OrientedPlane
{
    Vec3 point = Vec3::Zero();
    Vec3 normal = Vec3::UnitZ(); ///< unit
    double side(const Vec3& x) const { return (x - point).dot(normal); }
};

/// Feed rollers: the deck marks the particles on the plane's positive side kHeld, moving at
/// the feed velocity; each is released when its centre reaches the plane (side <= 0).
struct FeedSetup
{
    bool enabled = false;
    OrientedPlane release;
};

/// Outflow: a particle whose centre passes to the negative side of the plane is retired.
struct OutflowSetup
{
    bool enabled = false;
    OrientedPlane plane;
};

/// Crossing monitor: the first time any particle's centre lies on the positive side (the
/// direction of travel), and the particles and mass there.
struct MonitorPlane
{
    std::string name;
    OrientedPlane plane;
};

/// An effect of the effects library as the deck switched it on (for summary.json).
struct EffectRecord
{
    std::string type;
    double magnitude = 0;
};

/// The effects library's part of a setup ([[effects]]): what the baseline model leaves out,
/// each at its magnitude. Empty (and factor 1) for the baseline.
struct EffectsSetup
{
    std::vector<physics::StalkFrame> stalks; ///< where each [[stalk]] lies, for bond effects
    std::vector<physics::BondEffect> bond;   ///< applied to every bond as it forms
    physics::AirDrag air_drag;               ///< body force on free particles
    double feed_speed_factor = 1.0;          ///< on the [feed] velocity
    std::vector<EffectRecord> applied;

    /// The stalk that holds both particles, or nullptr.
    const physics::StalkFrame* stalkOf(GlobalId a, GlobalId b) const
    {
        for (const auto& s : stalks)
            if (s.contains(a) && s.contains(b))
                return &s;
        return nullptr;
    }
};

struct Setup
{
    ParticleStore particles;
    std::vector<MaterialSpec> materials;
    std::vector<std::string> material_names;
    std::vector<std::string> group_names;
    PairTable<Interaction> interactions;
    BondingSetup bonding;
    std::vector<PlaneWall> walls;
    std::vector<mesh::BodySpec> bodies; ///< triangle-mesh walls and their motion
    physics::ContactModel contact_model;
    physics::BondModel bond_model;
    Vec3 gravity = Vec3::Zero(); ///< m/s^2
    double dt = 0.0;             ///< s
    double skin = 0.0;           ///< m, Verlet skin
    double local_damping = 0.0;  ///< Potyondy & Cundall non-viscous damping alpha, [0, 1)
    FeedSetup feed;
    OutflowSetup outflow;
    std::vector<MonitorPlane> monitors;
    EffectsSetup effects;
};

} // namespace stalkdem
