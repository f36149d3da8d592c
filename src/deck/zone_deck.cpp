#include "deck/zone_deck.hpp"

#include <fmt/format.h>

#include <algorithm>

namespace stalkdem::deck
{

namespace
{

OrientedPlane readPlane(const DeckTable& t)
{
    OrientedPlane pl;
    pl.point = t.lengthVec3("point");
    const Vec3 n = t.vec3("normal");
    if (!(n.norm() > 0))
        t.fail("normal", "expected a non-zero normal vector");
    pl.normal = n.normalized();
    return pl;
}

/// [feed]: every particle (of `group`, if given) on the positive side of the plane is held
/// and moves at `velocity` until its centre reaches the plane.
void readFeed(const DeckTable& root, Setup& setup)
{
    if (!root.has("feed"))
        return;
    const DeckTable t = root.table("feed");
    FeedSetup& feed = setup.feed;
    feed.enabled = true;
    feed.release = readPlane(t);
    const Vec3 v = t.vec3("velocity") * setup.effects.feed_speed_factor;
    if (!(v.dot(feed.release.normal) < 0))
        t.fail("velocity", "expected a feed velocity towards the release plane (against 'normal')");
    int group = -1;
    if (t.has("group"))
    {
        const std::string g = t.string("group");
        const auto& names = setup.group_names;
        const auto it = std::find(names.begin(), names.end(), g);
        if (it == names.end())
            t.fail("group", fmt::format("no particle belongs to group \"{}\"", g));
        group = static_cast<int>(it - names.begin());
    }
    t.finish();
    ParticleStore& p = setup.particles;
    std::size_t held = 0;
    for (std::size_t i = 0; i < p.size(); ++i)
    {
        if ((group >= 0 && p.group[i] != group) || feed.release.side(p.position[i]) <= 0)
            continue;
        if (p.motion[i] != kFree)
            t.fail("", fmt::format("particle {} is both held by [feed] and constrained by "
                                   "[[motion]]; leave it to one of them",
                                   p.gid[i]));
        p.motion[i] = kHeld | kPrescribedTranslation | kPrescribedRotation;
        p.prescribed_velocity[i] = p.velocity[i] = v;
        p.prescribed_omega[i] = p.angular_velocity[i] = Vec3::Zero();
        ++held;
    }
    if (held == 0)
        t.fail("point", "no particle lies on the held side of the release plane (where 'normal' "
                        "points)");
}

void readOutflow(const DeckTable& root, Setup& setup)
{
    if (!root.has("outflow"))
        return;
    const DeckTable t = root.table("outflow");
    setup.outflow.enabled = true;
    setup.outflow.plane = readPlane(t);
    t.finish();
}

void readPlanes(const DeckTable& root, Setup& setup)
{
    for (const auto& t : root.tables("planes"))
    {
        MonitorPlane m;
        m.name = t.string("name");
        if (m.name.empty() ||
            m.name.find_first_not_of("abcdefghijklmnopqrstuvwxyzABCDEFGHIJKLMN"
                                     "OPQRSTUVWXYZ0123456789_") != std::string::npos)
            t.fail("name", "expected letters, digits or '_' (it names output columns)");
        for (const auto& other : setup.monitors)
            if (other.name == m.name)
                t.fail("name", "another [[planes]] entry has this name");
        m.plane = readPlane(t);
        t.finish();
        setup.monitors.push_back(std::move(m));
    }
}

} // namespace

void readZones(const DeckTable& root, Setup& setup)
{
    readFeed(root, setup);
    readOutflow(root, setup);
    readPlanes(root, setup);
}

} // namespace stalkdem::deck
