#include "io/checkpoint.hpp"

#include "io/h5_handles.hpp"

#include <fmt/format.h>

#include <fcntl.h>
#include <unistd.h>

#include <array>
#include <map>
#include <type_traits>

namespace stalkdem::io
{

namespace
{

constexpr const char* kFormat = "stalkdem-checkpoint";
// 2: bonds carry fracture_energy, dissipated; 3: /monitors/first_past (crossing monitors)
constexpr std::int64_t kVersion = 3;

/// HDF5 type and column count of one array element.
template <class T> struct Element;
template <> struct Element<double>
{
    static hid_t type() { return H5T_NATIVE_DOUBLE; }
    static constexpr hsize_t columns = 1;
};
template <> struct Element<Vec3>
{
    static hid_t type() { return H5T_NATIVE_DOUBLE; }
    static constexpr hsize_t columns = 3; // Eigen::Vector3d is three packed doubles
};
template <> struct Element<std::uint64_t>
{
    static hid_t type() { return H5T_NATIVE_UINT64; }
    static constexpr hsize_t columns = 1;
};
template <> struct Element<std::uint32_t>
{
    static hid_t type() { return H5T_NATIVE_UINT32; }
    static constexpr hsize_t columns = 1;
};
template <> struct Element<std::int32_t>
{
    static hid_t type() { return H5T_NATIVE_INT32; }
    static constexpr hsize_t columns = 1;
};
template <> struct Element<std::uint8_t>
{
    static hid_t type() { return H5T_NATIVE_UINT8; }
    static constexpr hsize_t columns = 1;
};
template <> struct Element<BondBreakMode> : Element<std::uint8_t>
{
    static_assert(sizeof(BondBreakMode) == 1);
};

template <class T>
void writeArray(hid_t loc, const char* name, const std::vector<T>& v,
                const std::filesystem::path& file)
{
    const std::array<hsize_t, 2> dims{v.size(), Element<T>::columns};
    const auto space = h5::checked<h5::Dataspace>(
        H5Screate_simple(Element<T>::columns == 1 ? 1 : 2, dims.data(), nullptr),
        "create a dataspace", file);
    const auto set = h5::checked<h5::Dataset>(H5Dcreate2(loc, name, Element<T>::type(), space.get(),
                                                         H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT),
                                              fmt::format("create dataset '{}'", name), file);
    if (!v.empty())
        h5::check(H5Dwrite(set.get(), Element<T>::type(), H5S_ALL, H5S_ALL, H5P_DEFAULT, v.data()),
                  fmt::format("write dataset '{}'", name), file);
}

[[noreturn]] void incomplete(const std::filesystem::path& file, const std::string& what)
{
    throw InputError(
        fmt::format("{}: not a complete stalkdem checkpoint: {}", file.string(), what));
}

template <class T>
void readArray(hid_t loc, const char* group, const char* name, std::vector<T>& v,
               const std::filesystem::path& file)
{
    if (H5Lexists(loc, name, H5P_DEFAULT) <= 0)
        incomplete(file, fmt::format("dataset {}/{} is missing", group, name));
    const h5::Dataset set(H5Dopen2(loc, name, H5P_DEFAULT));
    const h5::Dataspace space(H5Dget_space(set.get()));
    std::array<hsize_t, 2> dims{0, 1};
    const int rank = H5Sget_simple_extent_dims(space.get(), dims.data(), nullptr);
    if (rank < 1 || dims[1] != Element<T>::columns)
        incomplete(file, fmt::format("dataset {}/{} has the wrong shape", group, name));
    v.resize(dims[0]);
    if (!v.empty() &&
        H5Dread(set.get(), Element<T>::type(), H5S_ALL, H5S_ALL, H5P_DEFAULT, v.data()) < 0)
        incomplete(file, fmt::format("dataset {}/{} cannot be read", group, name));
}

template <class T> void writeScalar(hid_t loc, const char* name, T value)
{
    const h5::Dataspace space(H5Screate(H5S_SCALAR));
    const h5::Attribute attr(
        H5Acreate2(loc, name, Element<T>::type(), space.get(), H5P_DEFAULT, H5P_DEFAULT));
    H5Awrite(attr.get(), Element<T>::type(), &value);
}

template <class T> T readScalar(hid_t loc, const char* name, const std::filesystem::path& file)
{
    if (H5Aexists(loc, name) <= 0)
        incomplete(file, fmt::format("attribute '{}' is missing", name));
    const h5::Attribute attr(H5Aopen(loc, name, H5P_DEFAULT));
    T value{};
    if (H5Aread(attr.get(), Element<T>::type(), &value) < 0)
        incomplete(file, fmt::format("attribute '{}' cannot be read", name));
    return value;
}

void writeText(hid_t loc, const char* name, const std::string& text)
{
    const h5::Datatype type(H5Tcopy(H5T_C_S1));
    H5Tset_size(type.get(), std::max<std::size_t>(1, text.size()));
    const h5::Dataspace space(H5Screate(H5S_SCALAR));
    const h5::Attribute attr(
        H5Acreate2(loc, name, type.get(), space.get(), H5P_DEFAULT, H5P_DEFAULT));
    H5Awrite(attr.get(), type.get(), text.c_str());
}

std::string readText(hid_t loc, const char* name)
{
    if (H5Aexists(loc, name) <= 0)
        return {};
    const h5::Attribute attr(H5Aopen(loc, name, H5P_DEFAULT));
    const h5::Datatype type(H5Aget_type(attr.get()));
    std::string text(H5Tget_size(type.get()), '\0');
    H5Aread(attr.get(), type.get(), text.data());
    return text.substr(0, text.find('\0'));
}

h5::Group makeGroup(hid_t file, const char* name, const std::filesystem::path& path)
{
    return h5::checked<h5::Group>(H5Gcreate2(file, name, H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT),
                                  fmt::format("create group '{}'", name), path);
}

h5::Group openGroup(hid_t file, const char* name, const std::filesystem::path& path)
{
    if (H5Lexists(file, name, H5P_DEFAULT) <= 0)
        incomplete(path, fmt::format("group '{}' is missing", name));
    return h5::Group(H5Gopen2(file, name, H5P_DEFAULT));
}

void writeHeader(hid_t root, const SimulationState& s, const std::string& deck)
{
    writeText(root, "format", kFormat);
    writeScalar<std::uint64_t>(root, "version", static_cast<std::uint64_t>(kVersion));
    writeText(root, "deck", deck);
    writeScalar<std::uint64_t>(root, "step", static_cast<std::uint64_t>(s.step));
    writeScalar(root, "time", s.time);
    writeScalar<std::uint8_t>(root, "bonds_formed", s.bonds_formed ? 1 : 0);
    writeScalar<std::uint64_t>(root, "bonds_broken", s.bonds_broken);
    writeScalar(root, "contact_elastic", s.contact_elastic);
    writeScalar(root, "bond_elastic", s.bond_elastic);
    writeScalar(root, "dissipated", s.dissipated);
    writeScalar(root, "external_work", s.external_work);
}

void readHeader(hid_t root, SimulationState& s, const std::filesystem::path& file)
{
    if (readText(root, "format") != kFormat)
        throw InputError(fmt::format("{}: not a stalkdem checkpoint (no format attribute \"{}\")",
                                     file.string(), kFormat));
    const auto version = readScalar<std::uint64_t>(root, "version", file);
    if (version != static_cast<std::uint64_t>(kVersion))
        throw InputError(fmt::format("{}: checkpoint format version {}, this stalkdem reads {}",
                                     file.string(), version, kVersion));
    s.step = static_cast<std::int64_t>(readScalar<std::uint64_t>(root, "step", file));
    s.time = readScalar<double>(root, "time", file);
    s.bonds_formed = readScalar<std::uint8_t>(root, "bonds_formed", file) != 0;
    s.bonds_broken = readScalar<std::uint64_t>(root, "bonds_broken", file);
    s.contact_elastic = readScalar<double>(root, "contact_elastic", file);
    s.bond_elastic = readScalar<double>(root, "bond_elastic", file);
    s.dissipated = readScalar<double>(root, "dissipated", file);
    s.external_work = readScalar<double>(root, "external_work", file);
}

/// The entry lists as columns (what the file holds).
struct Columns
{
    std::vector<std::uint64_t> pair_a, pair_b, wall_id, body_id;
    std::vector<std::uint32_t> wall, body;
    std::vector<Vec3> pair_disp, wall_disp, body_normal, body_disp;
    std::vector<double> angle, omega, alpha, work, power;
    std::vector<Vec3> force, torque;
    std::vector<double> first_past;
};

Columns toColumns(const SimulationState& s)
{
    Columns c;
    for (const auto& e : s.pair_history)
    {
        c.pair_a.push_back(e.a);
        c.pair_b.push_back(e.b);
        c.pair_disp.push_back(e.disp);
    }
    for (const auto& e : s.wall_history)
    {
        c.wall.push_back(e.wall);
        c.wall_id.push_back(e.id);
        c.wall_disp.push_back(e.disp);
    }
    for (const auto& e : s.body_history)
    {
        c.body.push_back(e.body);
        c.body_id.push_back(e.id);
        c.body_normal.push_back(e.normal);
        c.body_disp.push_back(e.disp);
    }
    for (const auto& d : s.bodies)
    {
        c.angle.push_back(d.angle);
        c.omega.push_back(d.omega);
        c.alpha.push_back(d.alpha);
        c.work.push_back(d.work);
        c.power.push_back(d.load.power);
        c.force.push_back(d.load.force);
        c.torque.push_back(d.load.torque);
    }
    c.first_past = s.first_past;
    return c;
}

void fromColumns(const Columns& c, SimulationState& s, const std::filesystem::path& file)
{
    if (c.pair_b.size() != c.pair_a.size() || c.pair_disp.size() != c.pair_a.size() ||
        c.wall_id.size() != c.wall.size() || c.wall_disp.size() != c.wall.size() ||
        c.body_id.size() != c.body.size() || c.body_normal.size() != c.body.size() ||
        c.body_disp.size() != c.body.size() || c.omega.size() != c.angle.size() ||
        c.alpha.size() != c.angle.size() || c.work.size() != c.angle.size() ||
        c.power.size() != c.angle.size() || c.force.size() != c.angle.size() ||
        c.torque.size() != c.angle.size())
        incomplete(file, "contact or body arrays of different lengths");
    for (std::size_t k = 0; k < c.pair_a.size(); ++k)
        s.pair_history.push_back({c.pair_a[k], c.pair_b[k], c.pair_disp[k]});
    for (std::size_t k = 0; k < c.wall.size(); ++k)
        s.wall_history.push_back({c.wall[k], c.wall_id[k], c.wall_disp[k]});
    for (std::size_t k = 0; k < c.body.size(); ++k)
        s.body_history.push_back({c.body[k], c.body_id[k], c.body_normal[k], c.body_disp[k]});
    for (std::size_t k = 0; k < c.angle.size(); ++k)
        s.bodies.push_back({c.angle[k], c.omega[k], c.alpha[k], c.work[k],
                            mesh::BodyLoad{c.force[k], c.torque[k], c.power[k]}});
    s.first_past = c.first_past;
}

/// The same list for writing and reading, so the two cannot drift apart.
template <class F, class C> void columnFields(F&& f, C& c)
{
    f("contacts", "a", c.pair_a);
    f("contacts", "b", c.pair_b);
    f("contacts", "disp", c.pair_disp);
    f("walls", "wall", c.wall);
    f("walls", "id", c.wall_id);
    f("walls", "disp", c.wall_disp);
    f("bodies", "body", c.body);
    f("bodies", "id", c.body_id);
    f("bodies", "normal", c.body_normal);
    f("bodies", "disp", c.body_disp);
    f("body_dynamics", "angle", c.angle);
    f("body_dynamics", "omega", c.omega);
    f("body_dynamics", "alpha", c.alpha);
    f("body_dynamics", "work", c.work);
    f("body_dynamics", "power", c.power);
    f("body_dynamics", "force", c.force);
    f("body_dynamics", "torque", c.torque);
    f("monitors", "first_past", c.first_past);
}

constexpr std::array<const char*, 7> kGroups = {"particles", "bonds",         "contacts", "walls",
                                                "bodies",    "body_dynamics", "monitors"};

/// Flushes the file's data to the disk before the rename makes it the checkpoint.
void syncToDisk(const std::filesystem::path& file)
{
    const int fd = ::open(file.c_str(), O_RDONLY);
    if (fd < 0 || ::fsync(fd) != 0)
    {
        if (fd >= 0)
            ::close(fd);
        throw std::runtime_error(
            fmt::format("{}: cannot flush the checkpoint to disk", file.string()));
    }
    ::close(fd);
}

} // namespace

void writeCheckpoint(const std::filesystem::path& file, const SimulationState& s,
                     const std::string& deck)
{
    const std::filesystem::path tmp = file.string() + ".tmp";
    {
        auto f =
            h5::checked<h5::File>(H5Fcreate(tmp.c_str(), H5F_ACC_TRUNC, H5P_DEFAULT, H5P_DEFAULT),
                                  "create the checkpoint", tmp);
        writeHeader(f.get(), s, deck);
        std::map<std::string, h5::Group> groups;
        for (const char* g : kGroups)
            groups.emplace(g, makeGroup(f.get(), g, tmp));
        ParticleStore::fields([&](const char* name, const auto& v)
                              { writeArray(groups.at("particles").get(), name, v, tmp); },
                              s.particles);
        BondStore::fields([&](const char* name, const auto& v)
                          { writeArray(groups.at("bonds").get(), name, v, tmp); },
                          s.bonds);
        const Columns c = toColumns(s);
        columnFields([&](const char* g, const char* name, const auto& v)
                     { writeArray(groups.at(g).get(), name, v, tmp); },
                     c);
        groups.clear();
        h5::check(f.close(), "close the checkpoint", tmp);
    }
    syncToDisk(tmp);
    std::error_code ec;
    std::filesystem::rename(tmp, file, ec);
    if (ec)
        throw std::runtime_error(fmt::format("{}: cannot replace the checkpoint with {}: {}",
                                             file.string(), tmp.string(), ec.message()));
}

SimulationState readCheckpoint(const std::filesystem::path& file)
{
    if (!std::filesystem::is_regular_file(file))
        throw InputError(fmt::format("{}: checkpoint file not found", file.string()));
    if (H5Fis_hdf5(file.c_str()) <= 0)
        throw InputError(
            fmt::format("{}: not a stalkdem checkpoint (not an HDF5 file)", file.string()));
    const h5::File f(H5Fopen(file.c_str(), H5F_ACC_RDONLY, H5P_DEFAULT));
    if (!f)
        throw InputError(fmt::format("{}: cannot open the checkpoint", file.string()));
    SimulationState s;
    readHeader(f.get(), s, file);
    {
        const h5::Group g = openGroup(f.get(), "particles", file);
        ParticleStore::fields([&](const char* name, auto& v)
                              { readArray(g.get(), "particles", name, v, file); },
                              s.particles);
        s.particles.n_owned = s.particles.size();
        ParticleStore::fields(
            [&](const char* name, const auto& v)
            {
                if (v.size() != s.particles.size())
                    incomplete(file, fmt::format("particles/{} has {} rows, gid has {}", name,
                                                 v.size(), s.particles.size()));
            },
            s.particles);
    }
    {
        const h5::Group g = openGroup(f.get(), "bonds", file);
        BondStore::fields([&](const char* name, auto& v)
                          { readArray(g.get(), "bonds", name, v, file); },
                          s.bonds);
        BondStore::fields(
            [&](const char* name, const auto& v)
            {
                if (v.size() != s.bonds.size())
                    incomplete(file, fmt::format("bonds/{} has {} rows, gid_a has {}", name,
                                                 v.size(), s.bonds.size()));
            },
            s.bonds);
    }
    Columns c;
    columnFields(
        [&](const char* g, const char* name, auto& v)
        {
            const h5::Group group = openGroup(f.get(), g, file);
            readArray(group.get(), g, name, v, file);
        },
        c);
    fromColumns(c, s, file);
    return s;
}

} // namespace stalkdem::io
