#include "deck/effects_deck.hpp"

#include "core/registry.hpp"

#include <fmt/format.h>

#include <set>
#include <string_view>
#include <utility>

namespace stalkdem::deck
{

namespace
{

constexpr std::string_view kFeedSpeed = "feed_speed";
constexpr std::string_view kFeedSpeedSummary =
    "the [feed] velocity x (1 + magnitude) (the paper gives no feed speed)";

template <class E>
concept HasProblem = requires(const E& e)
{
    e.problem();
};
template <class E>
concept HasPrepare = requires(E& e)
{
    e.prepare();
};

/// An effect's own keys, read by the names its parameters() lists.
template <class E> void readParameters(const DeckTable& t, E& e)
{
    e.parameters(
        [&](const char* key, double& value, physics::ParamKind kind)
        {
            if (t.has(key))
                value = kind == physics::ParamKind::kLength ? t.length(key) : t.number(key);
        });
}

template <class E> void check(const DeckTable& t, E& e)
{
    if constexpr (HasPrepare<E>)
        e.prepare();
    if constexpr (HasProblem<E>)
        if (const std::string_view p = e.problem(); !p.empty())
            t.fail("magnitude", std::string(p));
}

/// A bond effect: only bonds formed in the run can carry it, and the ones that place a bond
/// on its stalk need the stalk where it was built.
void readBondEffect(const DeckTable& t, Setup& setup, physics::BondEffect e)
{
    if (!setup.bonding.enabled)
        t.fail("type", "a bond effect needs bonds: add a [bonding] table");
    const auto [needs_stalk, needs_position] = std::visit(
        [](const auto& m)
        {
            using E = std::decay_t<decltype(m)>;
            return std::pair(E::needs_stalk, E::needs_stalk_position);
        },
        e);
    if (needs_stalk && setup.effects.stalks.empty())
        t.fail("type", "this effect acts on stalk bonds: the deck has no [[stalk]]");
    if (needs_position && setup.bonding.time > 0)
        t.fail("type", "this effect locates bonds on the stalk as built: it needs [bonding] "
                       "time = 0 (bonds formed before anything moves)");
    std::visit(
        [&](auto& m)
        {
            m.magnitude = t.number("magnitude");
            readParameters(t, m);
            check(t, m);
        },
        e);
    if (std::visit([](const auto& m) { return m.magnitude; }, e) == 0)
        return; // the baseline: nothing to apply
    if (const auto* w = std::get_if<physics::Moisture>(&e))
    {
        ParticleStore& p = setup.particles;
        for (std::size_t i = 0; i < p.size(); ++i)
            for (const auto& s : setup.effects.stalks)
                if (s.contains(p.gid[i]))
                    p.youngs_modulus[i] *= w->contactModulusFactor();
    }
    setup.effects.bond.push_back(std::move(e));
}

void readAirDrag(const DeckTable& t, Setup& setup)
{
    physics::AirDrag& a = setup.effects.air_drag;
    a.magnitude = t.checked("magnitude", t.number("magnitude"), t.number("magnitude") >= 0,
                            "a drag coefficient >= 0");
    a.air_density = t.number("air_density", a.air_density);
    t.checked("air_density", a.air_density, a.air_density > 0, "a density > 0 (kg/m^3)");
    a.swirl = t.number("swirl", a.swirl);
    a.rotor_rpm = t.number("rotor_rpm", a.rotor_rpm);
    a.axis_point = t.lengthVec3("axis_point", a.axis_point);
    a.axis = t.vec3("axis", a.axis);
    if (!(a.axis.norm() > 0))
        t.fail("axis", "expected a non-zero rotor axis");
    a.axis.normalize();
}

void readFeedSpeed(const DeckTable& root, const DeckTable& t, Setup& setup)
{
    if (!root.has("feed"))
        t.fail("type", "the feed_speed effect scales the [feed] velocity: the deck has no [feed]");
    const double m = t.number("magnitude");
    t.checked("magnitude", m, 1.0 + m > 0, "a magnitude > -1 (the factor is 1 + magnitude)");
    setup.effects.feed_speed_factor = 1.0 + m;
}

} // namespace

std::vector<std::string> effectCatalogue()
{
    std::vector<std::string> out;
    [&]<std::size_t... I>(std::index_sequence<I...>)
    {
        (out.push_back(fmt::format("{}: {}",
                                   std::variant_alternative_t<I, physics::BondEffect>::name,
                                   std::variant_alternative_t<I, physics::BondEffect>::summary)),
         ...);
    }
    (std::make_index_sequence<std::variant_size_v<physics::BondEffect>>{});
    out.push_back(fmt::format("{}: {}", physics::AirDrag::name, physics::AirDrag::summary));
    out.push_back(fmt::format("{}: {}", kFeedSpeed, kFeedSpeedSummary));
    return out;
}

void readEffects(const DeckTable& root, Setup& setup, std::vector<std::string>& notes)
{
    if (!root.has("effects"))
        return;
    std::vector<std::string> names = namesOf<physics::BondEffect>();
    names.emplace_back(physics::AirDrag::name);
    names.emplace_back(kFeedSpeed);
    std::set<std::string> seen;
    for (const DeckTable& t : root.tables("effects"))
    {
        const std::string type = t.choice("type", names, t.string("type"));
        if (!seen.insert(type).second)
            t.fail("type", fmt::format("effect '{}' is given twice", type));
        if (auto e = makeByName<physics::BondEffect>(type))
            readBondEffect(t, setup, std::move(*e));
        else if (type == physics::AirDrag::name)
            readAirDrag(t, setup);
        else
            readFeedSpeed(root, t, setup);
        t.finish();
        const double m = t.number("magnitude");
        setup.effects.applied.push_back({type, m});
        notes.push_back(fmt::format("effect {:<12} magnitude {}", type, m));
    }
}

} // namespace stalkdem::deck
