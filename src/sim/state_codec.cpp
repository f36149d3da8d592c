#include "sim/state_codec.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cstring>
#include <numeric>
#include <stdexcept>
#include <tuple>
#include <type_traits>

namespace stalkdem::codec
{

namespace
{

// The arrays are copied as bytes. Eigen's fixed-size Vec3 is not formally trivially copyable
// (it declares its own copy operations), but it holds exactly a plain double[3] with no
// padding or pointers, so its bytes are its value (the HDF5 checkpoint relies on the same).
static_assert(sizeof(Vec3) == 3 * sizeof(double) && std::is_standard_layout_v<Vec3>);

template <class T> void put(Bytes& out, const T& v)
{
    const std::size_t at = out.size();
    out.resize(at + sizeof(T));
    std::memcpy(out.data() + at, &v, sizeof(T));
}

template <class T> void putArray(Bytes& out, const T* data, std::size_t n)
{
    put(out, static_cast<std::uint64_t>(n));
    const std::size_t at = out.size();
    out.resize(at + n * sizeof(T));
    if (n > 0)
        std::memcpy(out.data() + at, data, n * sizeof(T));
}

class Reader
{
  public:
    Reader(std::span<const std::byte> in, std::size_t& offset) : _in(in), _off(offset) {}
    template <class T> T get()
    {
        T v;
        need(sizeof(T));
        std::memcpy(&v, _in.data() + _off, sizeof(T));
        _off += sizeof(T);
        return v;
    }
    template <class T> void getArray(std::vector<T>& v)
    {
        const auto n = get<std::uint64_t>();
        need(n * sizeof(T));
        const std::size_t at = v.size();
        v.resize(at + n);
        if (n > 0)
            std::memcpy(static_cast<void*>(v.data() + at), _in.data() + _off, n * sizeof(T));
        _off += n * sizeof(T);
    }

  private:
    void need(std::size_t n) const
    {
        if (_off + n > _in.size())
            throw std::runtime_error(fmt::format(
                "packed state ends early: {} bytes wanted at byte {} of {}", n, _off, _in.size()));
    }
    std::span<const std::byte> _in;
    std::size_t& _off;
};

template <class T> void putVector(Bytes& out, const std::vector<T>& v)
{
    putArray(out, v.data(), v.size());
}

template <class V> void keepRows(V& v, const std::vector<std::size_t>& rows)
{
    V out;
    out.reserve(rows.size());
    for (std::size_t r : rows)
        out.push_back(v[r]);
    v.swap(out);
}

} // namespace

void pack(const SimulationState& s, Bytes& out)
{
    put(out, s.step);
    put(out, s.time);
    put(out, static_cast<std::uint8_t>(s.bonds_formed));
    put(out, s.bonds_broken);
    put(out, s.contact_elastic);
    put(out, s.bond_elastic);
    put(out, s.dissipated);
    put(out, s.external_work);
    putVector(out, s.first_past);
    std::vector<std::size_t> all(s.particles.size());
    std::iota(all.begin(), all.end(), 0);
    packParticles(s.particles, all, out);
    BondStore::fields([&](const char*, const auto& v) { putVector(out, v); }, s.bonds);
    putVector(out, s.pair_history);
    putVector(out, s.wall_history);
    putVector(out, s.body_history);
    putVector(out, s.bodies);
}

SimulationState unpack(std::span<const std::byte> in, std::size_t& offset)
{
    Reader r(in, offset);
    SimulationState s;
    s.step = r.get<std::int64_t>();
    s.time = r.get<double>();
    s.bonds_formed = r.get<std::uint8_t>() != 0;
    s.bonds_broken = r.get<std::uint64_t>();
    s.contact_elastic = r.get<double>();
    s.bond_elastic = r.get<double>();
    s.dissipated = r.get<double>();
    s.external_work = r.get<double>();
    r.getArray(s.first_past);
    unpackParticles(in, offset, s.particles);
    s.particles.n_owned = s.particles.size();
    BondStore::fields([&](const char*, auto& v) { r.getArray(v); }, s.bonds);
    s.bonds.a.assign(s.bonds.size(), 0);
    s.bonds.b.assign(s.bonds.size(), 0);
    r.getArray(s.pair_history);
    r.getArray(s.wall_history);
    r.getArray(s.body_history);
    r.getArray(s.bodies);
    return s;
}

void packParticles(const ParticleStore& p, std::span<const std::size_t> rows, Bytes& out)
{
    ParticleStore::fields(
        [&](const char*, const auto& v)
        {
            using T = typename std::decay_t<decltype(v)>::value_type;
            put(out, static_cast<std::uint64_t>(rows.size()));
            const std::size_t at = out.size();
            out.resize(at + rows.size() * sizeof(T));
            std::byte* dst = out.data() + at;
            for (std::size_t r : rows)
            {
                std::memcpy(dst, &v[r], sizeof(T));
                dst += sizeof(T);
            }
        },
        p);
}

void unpackParticles(std::span<const std::byte> in, std::size_t& offset, ParticleStore& into)
{
    Reader r(in, offset);
    ParticleStore::fields([&](const char*, auto& v) { r.getArray(v); }, into);
    std::size_t n = into.gid.size();
    ParticleStore::fields(
        [&](const char* name, const auto& v)
        {
            if (v.size() != n)
                throw std::runtime_error(fmt::format(
                    "packed particles: field {} has {} rows, gid has {}", name, v.size(), n));
        },
        into);
}

void appendParticles(ParticleStore& into, const ParticleStore& from,
                     std::span<const std::size_t> rows)
{
    ParticleStore::fields(
        [&](const char*, auto& to, const auto& src)
        {
            to.reserve(to.size() + rows.size());
            for (std::size_t r : rows)
                to.push_back(src[r]);
        },
        into, from);
}

void appendBonds(BondStore& into, const BondStore& from, std::span<const std::size_t> rows)
{
    BondStore::fields(
        [&](const char*, auto& to, const auto& src)
        {
            for (std::size_t r : rows)
                to.push_back(src[r]);
        },
        into, from);
    for (std::size_t r : rows)
    {
        into.a.push_back(r < from.a.size() ? from.a[r] : 0);
        into.b.push_back(r < from.b.size() ? from.b[r] : 0);
    }
}

SimulationState merge(std::vector<SimulationState> parts)
{
    if (parts.empty())
        return {};
    // The largest part is taken over as it is (a migration keeps most particles where they
    // were), the others are appended; rows are permuted only when out of order.
    std::size_t base = 0;
    for (std::size_t k = 1; k < parts.size(); ++k)
        if (parts[k].particles.size() + parts[k].bonds.size() >
            parts[base].particles.size() + parts[base].bonds.size())
            base = k;
    const std::int64_t step = parts.front().step;
    const double time = parts.front().time;
    const bool formed = parts.front().bonds_formed;
    SimulationState s = std::move(parts[base]);
    s.step = step;
    s.time = time;
    s.bonds_formed = formed;
    s.bonds.a.resize(s.bonds.size(), 0);
    s.bonds.b.resize(s.bonds.size(), 0);
    for (std::size_t k = 0; k < parts.size(); ++k)
    {
        if (k == base)
            continue;
        SimulationState& part = parts[k];
        s.bonds_broken += part.bonds_broken;
        s.contact_elastic += part.contact_elastic;
        s.bond_elastic += part.bond_elastic;
        s.dissipated += part.dissipated;
        s.external_work += part.external_work;
        if (part.first_past.size() != s.first_past.size())
            throw std::invalid_argument("states with different numbers of crossing monitors");
        for (std::size_t m = 0; m < s.first_past.size(); ++m)
            s.first_past[m] = std::min(s.first_past[m], part.first_past[m]);
        std::vector<std::size_t> all(part.particles.size());
        std::iota(all.begin(), all.end(), 0);
        appendParticles(s.particles, part.particles, all);
        all.resize(part.bonds.size());
        std::iota(all.begin(), all.end(), 0);
        appendBonds(s.bonds, part.bonds, all);
        s.pair_history.insert(s.pair_history.end(), part.pair_history.begin(),
                              part.pair_history.end());
        s.wall_history.insert(s.wall_history.end(), part.wall_history.begin(),
                              part.wall_history.end());
        s.body_history.insert(s.body_history.end(), part.body_history.begin(),
                              part.body_history.end());
        if (s.bodies.empty())
            s.bodies = part.bodies;
    }
    // particles by gid
    const auto& gid = s.particles.gid;
    if (!std::is_sorted(gid.begin(), gid.end()))
    {
        std::vector<std::size_t> order(gid.size());
        std::iota(order.begin(), order.end(), 0);
        std::sort(order.begin(), order.end(),
                  [&](std::size_t x, std::size_t y) { return gid[x] < gid[y]; });
        ParticleStore::fields([&](const char*, auto& v) { keepRows(v, order); }, s.particles);
    }
    for (std::size_t k = 1; k < gid.size(); ++k)
        if (gid[k] == gid[k - 1])
            throw std::runtime_error(fmt::format("particle {} is owned by two ranks", gid[k]));
    s.particles.n_owned = s.particles.size();
    // bonds by (gid_a, gid_b), once
    const auto bond_key = [&](std::size_t k)
    { return std::make_tuple(s.bonds.gid_a[k], s.bonds.gid_b[k]); };
    bool ordered = true;
    for (std::size_t k = 1; k < s.bonds.size() && ordered; ++k)
        ordered = bond_key(k - 1) < bond_key(k);
    if (!ordered)
    {
        std::vector<std::size_t> order(s.bonds.size());
        std::iota(order.begin(), order.end(), 0);
        std::stable_sort(order.begin(), order.end(),
                         [&](std::size_t x, std::size_t y) { return bond_key(x) < bond_key(y); });
        order.erase(std::unique(order.begin(), order.end(),
                                [&](std::size_t x, std::size_t y)
                                { return bond_key(x) == bond_key(y); }),
                    order.end());
        BondStore::fields([&](const char*, auto& v) { keepRows(v, order); }, s.bonds);
        keepRows(s.bonds.a, order);
        keepRows(s.bonds.b, order);
    }
    // springs
    auto& ph = s.pair_history;
    const auto pair_less = [](const PairHistoryEntry& x, const PairHistoryEntry& y)
    { return std::tie(x.a, x.b) < std::tie(y.a, y.b); };
    if (!std::is_sorted(ph.begin(), ph.end(), pair_less))
        std::stable_sort(ph.begin(), ph.end(), pair_less);
    ph.erase(std::unique(ph.begin(), ph.end(),
                         [](const PairHistoryEntry& x, const PairHistoryEntry& y)
                         { return x.a == y.a && x.b == y.b; }),
             ph.end());
    std::stable_sort(s.wall_history.begin(), s.wall_history.end(),
                     [](const WallHistoryEntry& x, const WallHistoryEntry& y)
                     { return std::tie(x.wall, x.id) < std::tie(y.wall, y.id); });
    std::stable_sort(s.body_history.begin(), s.body_history.end(),
                     [](const BodyHistoryEntry& x, const BodyHistoryEntry& y)
                     { return std::tie(x.body, x.id) < std::tie(y.body, y.id); });
    return s;
}

} // namespace stalkdem::codec
