#pragma once
/// \file
/// Contacts between particles and the triangle meshes of rigid bodies. Per body it keeps a
/// Verlet-style list of candidate triangles per particle (refreshed with the neighbour list and
/// whenever the body has moved more than half the skin), the tangential history of every
/// particle-body contact, and the loads the particles put on the body. Each contact is the
/// Hertz-Mindlin kernel between the sphere and the closest surface point, so a flat
/// triangulated surface acts as the analytic plane.

#include "core/exact_sum.hpp"
#include "mesh_io/rigid_body.hpp"
#include "mesh_io/surface_contacts.hpp"
#include "mesh_io/triangle_query.hpp"
#include "particles/particle_store.hpp"
#include "physics/contact/contact_types.hpp"
#include "physics/materials.hpp"

#include <Eigen/Geometry>

#include <algorithm>
#include <bit>
#include <cstdint>
#include <span>
#include <vector>

namespace stalkdem
{

class BodyContacts
{
  public:
    /// One surviving contact's tangential spring, matched to the next step's contacts by
    /// the direction of its normal.
    struct History
    {
        Vec3 normal;
        Vec3 disp;
    };
    /// Contact tallies of one force evaluation.
    struct Tally
    {
        double elastic = 0, dissipated = 0, work = 0;
    };

    BodyContacts() = default;
    void init(const mesh::BodySystem& bodies, std::size_t particles);

    /// Rebuilds the candidate lists that may be stale: all after a neighbour rebuild
    /// (`neighbor_builds` changed), otherwise those of bodies that moved more than skin/2.
    void refresh(const mesh::BodySystem& bodies, const ParticleStore& p, double skin,
                 std::size_t neighbor_builds);

    void clearLoads(std::size_t bodies) { _sums.assign(kSumsPerBody * bodies, ExactSum{}); }
    /// The loads on the bodies from the exact sums.
    std::vector<mesh::BodyLoad> loads() const;
    /// Per body: force x, y, z, torque x, y, z, power, each an exact (order-independent) sum
    /// over the contacts, so the total does not depend on which rank added which contact.
    std::span<ExactSum> loadSums() { return _sums; }
    static constexpr std::size_t kSumsPerBody = 7;
    std::size_t touching() const;
    /// Contact springs of particle i with body b (for checkpoints).
    const std::vector<History>& history(std::size_t b, std::size_t i) const
    {
        return _body[b].history[i];
    }
    /// (Used after init(), whose first refresh() marks the near bodies from these springs.)
    void setHistory(std::size_t b, std::size_t i, std::vector<History> h)
    {
        _body[b].history[i] = std::move(h);
    }

    /// Calls f(b), in increasing b, for each body that particle i may touch: those with
    /// candidate triangles or a spring for it. particle() adds nothing for the others, so
    /// visiting only these gives the same sums; it spares reading every body's lists for
    /// every particle, which cost a crusher run (17 bodies) a fifth of its step.
    template <class F> void forEachNearBody(std::size_t i, F&& f) const
    {
        std::uint64_t m = i < _near.size() ? _near[i] : ~std::uint64_t{0};
        while (m != 0)
        {
            const auto bit = static_cast<std::size_t>(std::countr_zero(m));
            m &= m - 1;
            const std::size_t last = bit < kSharedBit ? bit + 1 : _body.size();
            for (std::size_t b = bit; b < std::min(last, _body.size()); ++b)
                f(b);
        }
    }
    /// Forgets the candidate lists (rebuilt at the next refresh).
    void invalidate() { _builds = static_cast<std::size_t>(-1); }

    /// Adds the contacts of particle i with body b to (f, t); `props(b)` gives the pair
    /// properties of i with body b.
    template <class Model, class Props>
    void particle(const Model& model, const mesh::BodySystem& bodies, std::size_t b,
                  const ParticleStore& p, std::size_t i, double dt, const Props& props, Vec3& f,
                  Vec3& t, Tally& tally);

  private:
    /// Candidate triangles of body b per particle, and body b's bit of every particle in
    /// _near (set where it has candidates or springs, cleared otherwise).
    void rebuild(const mesh::BodySystem& bodies, std::size_t b, const ParticleStore& p,
                 double skin);
    /// Bodies 63 and up share the last bit (all of them are visited when it is set).
    static constexpr std::size_t kSharedBit = 63;
    static std::uint64_t nearBit(std::size_t b)
    {
        return std::uint64_t{1} << std::min(b, kSharedBit);
    }

    struct PerBody
    {
        mesh::MeshTopology topology;
        mesh::TriangleQuery query;
        mesh::Pose cached_pose;
        Vec3 lo, hi;                               ///< reference bounding box
        std::vector<std::uint32_t> offset, faces;  ///< candidate triangles per particle (CSR)
        std::vector<std::vector<History>> history; ///< per particle
    };
    std::vector<PerBody> _body;
    std::vector<std::uint64_t> _near; ///< per particle: bodies it may touch (nearBit)
    std::size_t _builds = static_cast<std::size_t>(-1);
    std::vector<ExactSum> _sums;
    mesh::SurfaceScratch _scratch;
    std::vector<mesh::SurfaceContact> _contacts;
    std::vector<History> _old;
    std::vector<std::uint32_t> _found;
};

template <class Model, class Props>
void BodyContacts::particle(const Model& model, const mesh::BodySystem& bodies, std::size_t b,
                            const ParticleStore& p, std::size_t i, double dt, const Props& props,
                            Vec3& f, Vec3& t, Tally& tally)
{
    PerBody& pb = _body[b];
    auto& hist = pb.history[i];
    const std::uint32_t first = pb.offset[i], last = pb.offset[i + 1];
    if (first == last && hist.empty())
        return;
    const mesh::Pose& pose = bodies.pose(b);
    const mesh::BodySpec& spec = bodies.spec(b);
    const Vec3 x = p.position[i];
    mesh::findSurfaceContacts(spec.mesh, pb.topology, pose.inverse(x), p.radius[i],
                              std::span(pb.faces.data() + first, last - first), _scratch,
                              _contacts);
    _old.swap(hist);
    hist.clear();
    if (_contacts.empty())
        return;
    const physics::PairProperties pp = props(b);
    const Vec3 pivot = pose.apply(spec.motion.axis_point);
    for (const mesh::SurfaceContact& c : _contacts)
    {
        physics::ContactInput in;
        in.normal = pose.rotation * c.normal;
        in.overlap = p.radius[i] - c.distance;
        in.arm_i = c.distance;
        in.arm_j = 0.0;
        in.omega_i = p.angular_velocity[i];
        in.omega_j = Vec3::Zero();
        const Vec3 q = pose.apply(c.point);
        const Vec3 v_wall = bodies.velocityAt(b, q);
        in.rel_velocity = v_wall - (p.velocity[i] + c.distance * in.omega_i.cross(in.normal));
        in.dt = dt;
        // The old spring whose normal is closest (within 60 degrees) continues here: a contact
        // that moves from a face across an edge to the next face keeps its history.
        Vec3 old = Vec3::Zero();
        double best = 0.5;
        std::size_t pick = _old.size();
        for (std::size_t k = 0; k < _old.size(); ++k)
            if (const double d = _old[k].normal.dot(in.normal); d > best)
            {
                best = d;
                pick = k;
            }
        if (pick < _old.size())
        {
            old = _old[pick].disp;
            _old[pick].normal.setZero(); // used
        }
        const physics::ContactResult r = model.evaluate(pp, in, old);
        hist.push_back({in.normal, r.tangential_disp});
        f += r.force;
        t += r.torque_i;
        ExactSum* load = _sums.data() + kSumsPerBody * b;
        const Vec3 torque = (x - pivot).cross(r.force) + r.torque_i;
        for (int axis = 0; axis < 3; ++axis)
        {
            load[axis].add(-r.force[axis]);
            load[3 + axis].add(-torque[axis]);
        }
        load[6].add(r.force.dot(v_wall));
        tally.elastic += r.elastic_energy;
        tally.dissipated += r.dissipated;
        tally.work += r.force.dot(v_wall) * dt;
    }
}

} // namespace stalkdem
