#include "io/snapshot_writer.hpp"

#include "io/h5_handles.hpp"
#include "io/resume_support.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <array>
#include <climits>
#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <fstream>
#include <numeric>
#include <optional>
#include <stdexcept>
#include <string>
#include <string_view>
#include <system_error>
#include <utility>
#include <vector>

namespace stalkdem
{
namespace
{

constexpr const char* kH5Name = "snapshots.h5";
constexpr const char* kXdmfName = "snapshots.xdmf";

/// Zero-padded so that groups sort by step in h5ls, h5py and ParaView's block list.
std::string group_name(std::int64_t step)
{
    return h5::step_group_name(step);
}

// ---------------------------------------------------------------------------------------------
// MPI helpers. Every check that can fail on one rank only is agreed on by all ranks before
// anybody throws, so a bad store on one rank cannot leave the others blocked in a collective.

bool all_ranks_ok(MPI_Comm comm, bool local_ok)
{
    int ok = local_ok ? 1 : 0;
    MPI_Allreduce(MPI_IN_PLACE, &ok, 1, MPI_INT, MPI_MIN, comm);
    return ok == 1;
}

/// Where this rank's buffer rows go in a dataset shared by all ranks.
struct RowSelection
{
    std::vector<hsize_t> rows; ///< file row of each local buffer row, strictly increasing
    hsize_t global = 0;        ///< rows over all ranks
};

// ---------------------------------------------------------------------------------------------
// Input checks

bool particle_store_ok(const ParticleStore& p)
{
    const std::size_t n = p.n_owned;
    return p.gid.size() >= n && p.material.size() >= n && p.radius.size() >= n &&
           p.position.size() >= n && p.velocity.size() >= n && p.angular_velocity.size() >= n &&
           p.force.size() >= n;
}

bool bond_store_ok(const BondStore& b)
{
    const std::size_t m = b.size();
    return b.gid_b.size() == m && b.state.size() == m && b.normal_force.size() == m &&
           b.shear_force.size() == m && b.sigma_max.size() == m && b.tau_max.size() == m;
}

// ---------------------------------------------------------------------------------------------
// Row order. Particle rows are sorted by gid and bond rows by (gid_a, gid_b) over all ranks, so
// the file does not depend on the rank count or on the order in which ranks hold particles.

/// What this rank writes, in the order of its rows in the file.
struct LocalOrder
{
    std::vector<std::size_t> particles; ///< owned indices [0, n_owned), sorted by gid
    std::vector<std::size_t> bonds;     ///< intact bonds with a owned here, by (gid_a, gid_b)
};

/// A bond is written by the rank that owns its particle a (see SnapshotWriter::write). Owned is
/// decided by gid, so a bond stored twice (once with a ghost as a) is picked once.
LocalOrder local_order(const ParticleStore& p, const BondStore& b)
{
    LocalOrder o;
    o.particles.resize(p.n_owned);
    std::iota(o.particles.begin(), o.particles.end(), std::size_t{0});
    std::sort(o.particles.begin(), o.particles.end(),
              [&p](std::size_t i, std::size_t j) { return p.gid[i] < p.gid[j]; });
    std::vector<GlobalId> owned;
    owned.reserve(o.particles.size());
    for (const std::size_t i : o.particles)
    {
        owned.push_back(p.gid[i]);
    }
    for (std::size_t k = 0; k < b.size(); ++k)
    {
        if ((b.state[k] == BondBreakMode::kIntact || b.state[k] == BondBreakMode::kDischarged) &&
            std::binary_search(owned.begin(), owned.end(), b.gid_a[k]))
        {
            o.bonds.push_back(k);
        }
    }
    // Stable: a pair stored twice keeps its store order, so the file is still deterministic.
    std::stable_sort(
        o.bonds.begin(), o.bonds.end(),
        [&b](std::size_t i, std::size_t j)
        { return std::pair(b.gid_a[i], b.gid_b[i]) < std::pair(b.gid_a[j], b.gid_b[j]); });
    return o;
}

/// One owned particle of some rank in the table that every rank holds at an output step.
struct RowEntry
{
    GlobalId gid;
    /// Bonds it writes as particle a; after RowTable's constructor: its first bond row.
    std::uint64_t bonds;
};
static_assert(sizeof(RowEntry) == 2 * sizeof(std::uint64_t), "gathered as two MPI_UINT64_T");

/// This rank's part of the table, with the bond counts of the picked (sorted) bonds.
std::vector<RowEntry> local_entries(const ParticleStore& p, const BondStore& b, const LocalOrder& o)
{
    std::vector<RowEntry> mine;
    mine.reserve(o.particles.size());
    std::size_t next_bond = 0;
    for (const std::size_t i : o.particles)
    {
        RowEntry e{p.gid[i], 0};
        // Both lists are sorted by gid (of a, for the bonds), so one merge pass counts them.
        while (next_bond < o.bonds.size() && b.gid_a[o.bonds[next_bond]] == e.gid)
        {
            ++e.bonds;
            ++next_bond;
        }
        mine.push_back(e);
    }
    return mine;
}

/// Collective. The entries of all ranks in rank order (every rank receives every gid). Kept
/// simple because it only runs at output steps; 16 bytes per particle on every rank.
std::vector<RowEntry> gather_all_gids(MPI_Comm comm, const std::vector<RowEntry>& mine,
                                      const std::filesystem::path& path)
{
    int size = 1;
    MPI_Comm_size(comm, &size);
    constexpr int kWords = 2; // MPI_UINT64_T per entry
    const int my_count = mine.size() > static_cast<std::size_t>(INT_MAX / kWords)
                             ? -1
                             : kWords * static_cast<int>(mine.size());
    std::vector<int> counts(static_cast<std::size_t>(size));
    MPI_Allgather(&my_count, 1, MPI_INT, counts.data(), 1, MPI_INT, comm);
    std::vector<int> displs(counts.size());
    long long total = 0;
    for (std::size_t r = 0; r < counts.size(); ++r)
    {
        if (counts[r] < 0 || total > INT_MAX - counts[r])
        {
            throw std::runtime_error("snapshot '" + path.string() +
                                     "': too many particles for the row lookup");
        }
        displs[r] = static_cast<int>(total);
        total += counts[r];
    }
    std::vector<RowEntry> all(static_cast<std::size_t>(total / kWords));
    MPI_Allgatherv(mine.data(), my_count, MPI_UINT64_T, all.data(), counts.data(), displs.data(),
                   MPI_UINT64_T, comm);
    return all;
}

/// The owned particles of all ranks in file order, with where each one's bonds start. Every
/// rank builds the same table from the same gathered entries, so they agree on every row.
class RowTable
{
  public:
    /// Throws (on every rank alike) when a gid is owned twice: its row would be ambiguous.
    RowTable(std::vector<RowEntry> all, const std::filesystem::path& path)
        : entries_(std::move(all))
    {
        std::sort(entries_.begin(), entries_.end(),
                  [](const RowEntry& x, const RowEntry& y) { return x.gid < y.gid; });
        const auto twice =
            std::adjacent_find(entries_.begin(), entries_.end(),
                               [](const RowEntry& x, const RowEntry& y) { return x.gid == y.gid; });
        if (twice != entries_.end())
        {
            throw std::runtime_error(fmt::format(
                "snapshot '{}': particle {} is owned more than once", path.string(), twice->gid));
        }
        for (RowEntry& e : entries_)
        {
            e.bonds = std::exchange(bonds_, bonds_ + e.bonds);
        }
    }

    /// File row of particle \p gid, or -1 when no rank owns it.
    std::int64_t row(GlobalId gid) const
    {
        const auto it = std::lower_bound(entries_.begin(), entries_.end(), gid,
                                         [](const RowEntry& e, GlobalId g) { return e.gid < g; });
        return it != entries_.end() && it->gid == gid ? it - entries_.begin() : -1;
    }
    /// First bond row of the particle in file row \p row (a valid row).
    std::uint64_t first_bond(std::int64_t row) const
    {
        return entries_[static_cast<std::size_t>(row)].bonds;
    }
    std::uint64_t particles() const { return entries_.size(); }
    std::uint64_t bonds() const { return bonds_; }

  private:
    std::vector<RowEntry> entries_; ///< sorted by gid: entry r is the particle in file row r
    std::uint64_t bonds_ = 0;       ///< bonds over all ranks
};

/// File rows of this rank's particles (in LocalOrder), strictly increasing.
RowSelection particle_rows(const ParticleStore& p, const LocalOrder& o, const RowTable& t)
{
    RowSelection s;
    s.global = t.particles();
    s.rows.reserve(o.particles.size());
    for (const std::size_t i : o.particles)
    {
        s.rows.push_back(static_cast<hsize_t>(t.row(p.gid[i])));
    }
    return s;
}

/// This rank's bonds: their file rows and their (a, b) rows into the particle arrays.
struct BondRows
{
    RowSelection rows;
    std::vector<std::int64_t> connectivity; ///< 2 per bond
};

/// Collective (agrees on the partner check). A bond's row is the first bond row of its
/// particle a plus its place among that particle's bonds, which are all on this rank.
BondRows bond_rows(MPI_Comm comm, const BondStore& b, const LocalOrder& o, const RowTable& t,
                   const std::filesystem::path& path)
{
    BondRows out;
    out.rows.global = t.bonds();
    out.rows.rows.reserve(o.bonds.size());
    out.connectivity.reserve(2 * o.bonds.size());
    bool found = true;
    std::uint64_t next_row = 0;
    for (std::size_t j = 0; j < o.bonds.size(); ++j)
    {
        const std::size_t k = o.bonds[j];
        const std::int64_t ra = t.row(b.gid_a[k]); // owned here, so always found
        const std::int64_t rb = t.row(b.gid_b[k]);
        if (j == 0 || b.gid_a[k] != b.gid_a[o.bonds[j - 1]])
        {
            next_row = t.first_bond(ra);
        }
        out.rows.rows.push_back(next_row++);
        out.connectivity.insert(out.connectivity.end(), {ra, rb});
        found = found && rb >= 0;
    }
    if (!all_ranks_ok(comm, found))
    {
        throw std::runtime_error("snapshot '" + path.string() +
                                 "': a bond joins a particle that no rank owns");
    }
    return out;
}

// ---------------------------------------------------------------------------------------------
// Column buffers: contiguous copies of what one rank writes, in the file's row order.

std::vector<double> flatten(const std::vector<Vec3>& v, const std::vector<std::size_t>& idx)
{
    std::vector<double> out;
    out.reserve(3 * idx.size());
    for (const std::size_t k : idx)
    {
        out.insert(out.end(), {v[k].x(), v[k].y(), v[k].z()});
    }
    return out;
}

template <class T> std::vector<T> pick(const std::vector<T>& v, const std::vector<std::size_t>& idx)
{
    std::vector<T> out;
    out.reserve(idx.size());
    for (const std::size_t k : idx)
    {
        out.push_back(v[k]);
    }
    return out;
}

/// One dataset to write: its name, types, row width and this rank's rows.
struct Column
{
    const char* name;
    hid_t file_type;
    hid_t mem_type;
    hsize_t width;     ///< 1: dataset of rank 1; otherwise rows x width
    const void* data;  ///< local rows, row-major
    const char* units; ///< nullptr: dimensionless index or id, no attribute
};

// ---------------------------------------------------------------------------------------------
// HDF5 helpers. Each throws std::runtime_error with the file path on failure.

using h5::check;
using h5::checked;

h5::File open_file(MPI_Comm comm, const std::filesystem::path& path, bool create)
{
    auto fapl = checked<h5::PropList>(H5Pcreate(H5P_FILE_ACCESS), "create access list", path);
    check(H5Pset_fapl_mpio(fapl.get(), comm, MPI_INFO_NULL), "select MPI-IO", path);
    // Every metadata operation below is made by all ranks alike, so let HDF5 do it collectively
    // instead of having each rank read the same metadata on its own.
    check(H5Pset_all_coll_metadata_ops(fapl.get(), true), "set collective metadata", path);
    check(H5Pset_coll_metadata_write(fapl.get(), true), "set collective metadata", path);
    if (create)
    {
        return checked<h5::File>(H5Fcreate(path.c_str(), H5F_ACC_TRUNC, H5P_DEFAULT, fapl.get()),
                                 "create file", path);
    }
    return checked<h5::File>(H5Fopen(path.c_str(), H5F_ACC_RDWR, fapl.get()), "reopen file", path);
}

/// A fresh group: a step written again (same run) replaces what was there.
h5::Group fresh_group(hid_t file, const std::string& name, const std::filesystem::path& path)
{
    const htri_t exists = H5Lexists(file, name.c_str(), H5P_DEFAULT);
    check(exists, "look up group " + name, path);
    if (exists > 0)
    {
        check(H5Ldelete(file, name.c_str(), H5P_DEFAULT), "replace group " + name, path);
    }
    return checked<h5::Group>(H5Gcreate2(file, name.c_str(), H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT),
                              "create group " + name, path);
}

void write_scalar_attribute(hid_t obj, const char* name, hid_t file_type, hid_t mem_type,
                            const void* value, const std::filesystem::path& path)
{
    auto space = checked<h5::Dataspace>(H5Screate(H5S_SCALAR), "create dataspace", path);
    auto attr = checked<h5::Attribute>(
        H5Acreate2(obj, name, file_type, space.get(), H5P_DEFAULT, H5P_DEFAULT),
        std::string("create attribute ") + name, path);
    check(H5Awrite(attr.get(), mem_type, value), std::string("write attribute ") + name, path);
}

/// Fixed-length string attribute (h5py reads it as bytes; no variable-length data in the
/// parallel file).
void write_string_attribute(hid_t obj, const char* name, std::string_view value,
                            const std::filesystem::path& path)
{
    auto type = checked<h5::Datatype>(H5Tcopy(H5T_C_S1), "copy string type", path);
    check(H5Tset_size(type.get(), value.empty() ? 1 : value.size()), "size string type", path);
    check(H5Tset_strpad(type.get(), H5T_STR_NULLPAD), "pad string type", path);
    const std::string buffer(value.empty() ? std::string(1, '\0') : std::string(value));
    write_scalar_attribute(obj, name, type.get(), type.get(), buffer.data(), path);
}

/// Selects this rank's rows in the file space, or nothing when it has none. One contiguous run
/// (the usual case when ranks own blocks of gids) is a hyperslab; scattered rows are a point
/// selection, listed in increasing file order so that they match the buffer row by row.
void select_rows(hid_t file_space, const RowSelection& s, hsize_t width, int rank,
                 const std::filesystem::path& path)
{
    const std::size_t n = s.rows.size();
    if (n == 0)
    {
        check(H5Sselect_none(file_space), "select rows", path);
        return;
    }
    if (s.rows.back() - s.rows.front() + 1 == n) // strictly increasing, so no gaps
    {
        const std::array<hsize_t, 2> start{s.rows.front(), 0};
        const std::array<hsize_t, 2> count{n, width};
        check(H5Sselect_hyperslab(file_space, H5S_SELECT_SET, start.data(), nullptr, count.data(),
                                  nullptr),
              "select rows", path);
        return;
    }
    std::vector<hsize_t> coords;
    coords.reserve(n * width * static_cast<std::size_t>(rank));
    for (const hsize_t row : s.rows)
    {
        for (hsize_t c = 0; c < width; ++c)
        {
            coords.push_back(row);
            if (rank == 2)
            {
                coords.push_back(c);
            }
        }
    }
    check(H5Sselect_elements(file_space, H5S_SELECT_SET, n * width, coords.data()), "select rows",
          path);
}

h5::Dataspace memory_space(std::size_t local, hsize_t width, int rank,
                           const std::filesystem::path& path)
{
    const std::array<hsize_t, 2> dims{local, width};
    auto space = checked<h5::Dataspace>(H5Screate_simple(rank, dims.data(), nullptr),
                                        "create memory space", path);
    if (local == 0)
    {
        check(H5Sselect_none(space.get()), "select rows", path);
    }
    return space;
}

/// Collective. Creates one dataset of s.global rows and writes this rank's rows of it.
void write_column(hid_t group, const Column& c, const RowSelection& s, hid_t dxpl,
                  const std::filesystem::path& path)
{
    const int rank = c.width == 1 ? 1 : 2;
    const std::array<hsize_t, 2> dims{s.global, c.width};
    auto file_space = checked<h5::Dataspace>(H5Screate_simple(rank, dims.data(), nullptr),
                                             "create dataspace", path);
    auto dcpl = checked<h5::PropList>(H5Pcreate(H5P_DATASET_CREATE), "create dcpl", path);
    // Every row is written right away, so skip HDF5's fill pass over the whole dataset.
    check(H5Pset_fill_time(dcpl.get(), H5D_FILL_TIME_NEVER), "set fill time", path);
    const std::string what = std::string("dataset ") + c.name;
    auto dset = checked<h5::Dataset>(H5Dcreate2(group, c.name, c.file_type, file_space.get(),
                                                H5P_DEFAULT, dcpl.get(), H5P_DEFAULT),
                                     "create " + what, path);
    if (c.units != nullptr)
    {
        write_string_attribute(dset.get(), "units", c.units, path);
    }
    if (s.global == 0)
    {
        return; // the same on every rank: nothing to write, the empty dataset is complete
    }
    select_rows(file_space.get(), s, c.width, rank, path);
    const auto mem_space = memory_space(s.rows.size(), c.width, rank, path);
    // A rank without rows passes a valid dummy pointer; HDF5 rejects a null buffer.
    const double dummy = 0.0;
    const void* buf = s.rows.empty() || c.data == nullptr ? &dummy : c.data;
    check(H5Dwrite(dset.get(), c.mem_type, mem_space.get(), file_space.get(), dxpl, buf),
          "write " + what, path);
}

h5::PropList collective_transfer(const std::filesystem::path& path)
{
    auto dxpl = checked<h5::PropList>(H5Pcreate(H5P_DATASET_XFER), "create dxpl", path);
    check(H5Pset_dxpl_mpio(dxpl.get(), H5FD_MPIO_COLLECTIVE), "set collective transfer", path);
    return dxpl;
}

// ---------------------------------------------------------------------------------------------
// The two halves of one snapshot

void write_particles(hid_t group, const ParticleStore& p, const std::vector<std::size_t>& order,
                     const RowSelection& s, hid_t dxpl, const std::filesystem::path& path)
{
    const auto id = pick(p.gid, order);
    const auto material = pick(p.material, order);
    const auto radius = pick(p.radius, order);
    const auto mass = pick(p.mass, order);
    const auto motion = pick(p.motion, order);
    const std::vector<std::int64_t> vertex(s.rows.begin(), s.rows.end());
    const auto position = flatten(p.position, order);
    const auto velocity = flatten(p.velocity, order);
    const auto omega = flatten(p.angular_velocity, order);
    const auto force = flatten(p.force, order);
    const std::array<Column, 10> columns{{
        {"id", H5T_STD_U64LE, H5T_NATIVE_UINT64, 1, id.data(), nullptr},
        {"material", H5T_STD_I32LE, H5T_NATIVE_INT32, 1, material.data(), nullptr},
        {"radius", H5T_IEEE_F64LE, H5T_NATIVE_DOUBLE, 1, radius.data(), "m"},
        {"mass", H5T_IEEE_F64LE, H5T_NATIVE_DOUBLE, 1, mass.data(), "kg"},
        {"motion", H5T_STD_U8LE, H5T_NATIVE_UINT8, 1, motion.data(), nullptr},
        {"position", H5T_IEEE_F64LE, H5T_NATIVE_DOUBLE, 3, position.data(), "m"},
        {"velocity", H5T_IEEE_F64LE, H5T_NATIVE_DOUBLE, 3, velocity.data(), "m/s"},
        {"angular_velocity", H5T_IEEE_F64LE, H5T_NATIVE_DOUBLE, 3, omega.data(), "rad/s"},
        {"force", H5T_IEEE_F64LE, H5T_NATIVE_DOUBLE, 3, force.data(), "N"},
        {"vertex_index", H5T_STD_I64LE, H5T_NATIVE_INT64, 1, vertex.data(), nullptr},
    }};
    for (const Column& c : columns)
    {
        write_column(group, c, s, dxpl, path);
    }
}

void write_bonds(hid_t group, const BondStore& b, const std::vector<std::size_t>& picked,
                 const std::vector<std::int64_t>& conn, const RowSelection& s, hid_t dxpl,
                 const std::filesystem::path& path)
{
    std::vector<GlobalId> ids;
    ids.reserve(2 * picked.size());
    for (const std::size_t k : picked)
    {
        ids.insert(ids.end(), {b.gid_a[k], b.gid_b[k]});
    }
    const auto normal = flatten(b.normal_force, picked);
    const auto shear = flatten(b.shear_force, picked);
    const auto sigma = pick(b.sigma_max, picked);
    const auto tau = pick(b.tau_max, picked);
    const std::array<Column, 6> columns{{
        {"bond_ids", H5T_STD_U64LE, H5T_NATIVE_UINT64, 2, ids.data(), nullptr},
        {"bond_connectivity", H5T_STD_I64LE, H5T_NATIVE_INT64, 2, conn.data(), nullptr},
        {"bond_normal_force", H5T_IEEE_F64LE, H5T_NATIVE_DOUBLE, 3, normal.data(), "N"},
        {"bond_shear_force", H5T_IEEE_F64LE, H5T_NATIVE_DOUBLE, 3, shear.data(), "N"},
        {"bond_sigma_max", H5T_IEEE_F64LE, H5T_NATIVE_DOUBLE, 1, sigma.data(), "Pa"},
        {"bond_tau_max", H5T_IEEE_F64LE, H5T_NATIVE_DOUBLE, 1, tau.data(), "Pa"},
    }};
    for (const Column& c : columns)
    {
        write_column(group, c, s, dxpl, path);
    }
}

// ---------------------------------------------------------------------------------------------
// XDMF text

/// One HDF5-backed DataItem; the number type and precision mirror the dataset exactly.
std::string data_item(const std::string& dims, const char* type, int precision,
                      const std::string& group, const char* dataset)
{
    return fmt::format("<DataItem Dimensions=\"{}\" NumberType=\"{}\" Precision=\"{}\" "
                       "Format=\"HDF\">{}:/{}/{}</DataItem>",
                       dims, type, precision, kH5Name, group, dataset);
}

std::string attribute(const char* name, const char* kind, const char* center,
                      const std::string& item)
{
    return fmt::format("          <Attribute Name=\"{}\" AttributeType=\"{}\" Center=\"{}\">\n"
                       "            {}\n"
                       "          </Attribute>\n",
                       name, kind, center, item);
}

std::string geometry(const std::string& group, std::uint64_t n)
{
    return fmt::format("          <Geometry GeometryType=\"XYZ\">\n"
                       "            {}\n"
                       "          </Geometry>\n",
                       data_item(fmt::format("{} 3", n), "Float", 8, group, "position"));
}

/// Particles as vertex cells. The explicit vertex_index connectivity is what makes ParaView's
/// Xdmf3 reader create the cells: without it the grid has points but nothing to render.
std::string particles_grid(const std::string& group, std::uint64_t n)
{
    const std::string n1 = fmt::format("{}", n);
    const std::string n3 = fmt::format("{} 3", n);
    std::string xml =
        fmt::format("        <Grid Name=\"particles\" GridType=\"Uniform\">\n"
                    "          <Topology TopologyType=\"Polyvertex\" NumberOfElements=\"{}\" "
                    "NodesPerElement=\"1\">\n"
                    "            {}\n"
                    "          </Topology>\n",
                    n, data_item(n1, "Int", 8, group, "vertex_index"));
    xml += geometry(group, n);
    xml += attribute("id", "Scalar", "Node", data_item(n1, "UInt", 8, group, "id"));
    xml += attribute("material", "Scalar", "Node", data_item(n1, "Int", 4, group, "material"));
    xml += attribute("radius", "Scalar", "Node", data_item(n1, "Float", 8, group, "radius"));
    xml += attribute("mass", "Scalar", "Node", data_item(n1, "Float", 8, group, "mass"));
    xml += attribute("motion", "Scalar", "Node", data_item(n1, "UChar", 1, group, "motion"));
    for (const char* name : {"velocity", "angular_velocity", "force"})
    {
        xml += attribute(name, "Vector", "Node", data_item(n3, "Float", 8, group, name));
    }
    return xml + "        </Grid>\n";
}

/// Bonds as two-node lines over the same points as the particles grid.
std::string bonds_grid(const std::string& group, std::uint64_t n, std::uint64_t m)
{
    const std::string m1 = fmt::format("{}", m);
    const std::string m3 = fmt::format("{} 3", m);
    std::string xml =
        fmt::format("        <Grid Name=\"bonds\" GridType=\"Uniform\">\n"
                    "          <Topology TopologyType=\"Polyline\" NumberOfElements=\"{}\" "
                    "NodesPerElement=\"2\">\n"
                    "            {}\n"
                    "          </Topology>\n",
                    m, data_item(fmt::format("{} 2", m), "Int", 8, group, "bond_connectivity"));
    xml += geometry(group, n);
    for (const char* name : {"bond_normal_force", "bond_shear_force"})
    {
        xml += attribute(name, "Vector", "Cell", data_item(m3, "Float", 8, group, name));
    }
    for (const char* name : {"bond_sigma_max", "bond_tau_max"})
    {
        xml += attribute(name, "Scalar", "Cell", data_item(m1, "Float", 8, group, name));
    }
    return xml + "        </Grid>\n";
}

/// One time step. Empty parts are left out: ParaView's XDMF (2) reader fails on zero-sized
/// HDF5 DataItems (the Xdmf3 readers cope), and an empty collection reads as an empty step.
std::string step_grid(std::int64_t step, double time, std::uint64_t n, std::uint64_t m)
{
    const std::string group = group_name(step);
    std::string xml =
        fmt::format("      <Grid Name=\"{}\" GridType=\"Collection\" CollectionType=\"Spatial\">\n"
                    "        <Time Value=\"{}\"/>\n",
                    group, time);
    if (n > 0)
    {
        xml += particles_grid(group, n);
        if (m > 0)
        {
            xml += bonds_grid(group, n, m);
        }
    }
    return xml + "      </Grid>\n";
}

void write_text_atomically(const std::filesystem::path& path, const std::string& text)
{
    std::filesystem::path tmp = path;
    tmp += ".tmp";
    {
        std::ofstream out(tmp, std::ios::binary | std::ios::trunc);
        out << text;
        out.close();
        if (!out)
        {
            throw std::runtime_error("cannot write '" + tmp.string() + "'");
        }
    }
    std::error_code ec;
    std::filesystem::rename(tmp, path, ec);
    if (ec)
    {
        throw std::runtime_error("cannot rename '" + tmp.string() + "' to '" + path.string() +
                                 "': " + ec.message());
    }
}

// ---------------------------------------------------------------------------------------------
// Resume: reading back what an earlier run left in snapshots.h5 (rank 0, serial driver)

/// What the index needs of one step kept in the file. Trivially copyable: it is broadcast as
/// bytes, which is fine because all ranks of a run share one architecture.
struct KeptStep
{
    std::int64_t step;
    double time;
    std::uint64_t n_particles;
    std::uint64_t n_bonds;
};

/// What a file to resume must be, for the messages.
constexpr const char* kFileKind = "snapshot file";

std::runtime_error not_ours(const std::filesystem::path& path, const std::string& why)
{
    return h5::notOurs(path, kFileKind, why);
}

/// Rows of a dataset of rank 1 or 2 (the XDMF dimensions); a missing one means not ours.
std::uint64_t dataset_rows(hid_t group, const char* name, const std::string& where,
                           const std::filesystem::path& path)
{
    const std::string what = where + "/" + name;
    const htri_t exists = H5Lexists(group, name, H5P_DEFAULT);
    check(exists, "look up dataset " + what, path);
    if (exists == 0)
    {
        throw not_ours(path, "no dataset " + what);
    }
    auto dset = checked<h5::Dataset>(H5Dopen2(group, name, H5P_DEFAULT), "open " + what, path);
    auto space = checked<h5::Dataspace>(H5Dget_space(dset.get()), "read " + what, path);
    std::array<hsize_t, 2> dims{};
    const int rank = H5Sget_simple_extent_ndims(space.get());
    if (rank < 1 || rank > 2)
    {
        throw not_ours(path, "dataset " + what + " has rank " + std::to_string(rank));
    }
    check(H5Sget_simple_extent_dims(space.get(), dims.data(), nullptr), "read " + what, path);
    return dims[0];
}

KeptStep read_kept_step(hid_t file, const std::string& name, std::int64_t step,
                        const std::filesystem::path& path)
{
    auto group =
        checked<h5::Group>(H5Gopen2(file, name.c_str(), H5P_DEFAULT), "open " + name, path);
    const auto stored = h5::readScalarAttribute<std::int64_t>(group.get(), "step", H5T_NATIVE_INT64,
                                                              name, path, kFileKind);
    if (stored != step)
    {
        throw not_ours(path, fmt::format("{}@step is {}", name, stored));
    }
    const auto time = h5::readScalarAttribute<double>(group.get(), "time", H5T_NATIVE_DOUBLE, name,
                                                      path, kFileKind);
    return {step, time, dataset_rows(group.get(), "id", name, path),
            dataset_rows(group.get(), "bond_ids", name, path)};
}

/// The step groups of a file to resume: those to keep (checked and read) and those to
/// delete (after the restart step).
struct StepSplit
{
    std::vector<KeptStep> kept;
    std::vector<std::string> dropped;
};

StepSplit split_steps(hid_t file, std::int64_t after_step, const std::filesystem::path& path)
{
    StepSplit split;
    for (const std::string& name : h5::link_names(file, path))
    {
        const std::int64_t step = h5::step_of_group(name);
        if (step < 0)
        {
            throw not_ours(path, "unexpected object /" + name);
        }
        if (step > after_step)
        {
            split.dropped.push_back(name);
        }
        else
        {
            split.kept.push_back(read_kept_step(file, name, step, path));
        }
    }
    return split;
}

/// Rank 0's part of SnapshotWriter::resume: nullopt when there is no file, else the steps
/// kept.
std::optional<std::vector<KeptStep>> resume_file(const std::filesystem::path& path,
                                                 std::int64_t after_step)
{
    std::error_code ec;
    if (!std::filesystem::exists(path, ec))
    {
        return std::nullopt;
    }
    auto file = checked<h5::File>(H5Fopen(path.c_str(), H5F_ACC_RDWR, H5P_DEFAULT),
                                  "open file to resume", path);
    StepSplit split = split_steps(file.get(), after_step, path);
    // Everything is checked before this first change, so a file that is not ours stays intact.
    // HDF5 does not reclaim the space of deleted groups: the file keeps its size (h5repack
    // would shrink it). That is harmless, and cheaper than copying the kept steps to a new file.
    for (const std::string& name : split.dropped)
    {
        check(H5Ldelete(file.get(), name.c_str(), H5P_DEFAULT), "delete group " + name, path);
    }
    check(file.close(), "close file", path);
    return std::move(split.kept);
}

/// Collective: rank 0's resume result on every rank (the others pass nullopt). A run keeps far
/// fewer than INT_MAX bytes of step records, so one int byte count suffices.
std::optional<std::vector<KeptStep>> broadcast_kept(MPI_Comm comm,
                                                    std::optional<std::vector<KeptStep>> kept)
{
    long long count = kept ? static_cast<long long>(kept->size()) : -1;
    MPI_Bcast(&count, 1, MPI_LONG_LONG, 0, comm);
    if (count < 0)
    {
        return std::nullopt;
    }
    if (!kept)
    {
        kept.emplace(static_cast<std::size_t>(count));
    }
    const int bytes = static_cast<int>(kept->size() * sizeof(KeptStep));
    if (bytes > 0)
    {
        MPI_Bcast(kept->data(), bytes, MPI_BYTE, 0, comm);
    }
    return kept;
}

} // namespace

// ---------------------------------------------------------------------------------------------

SnapshotWriter::SnapshotWriter(MPI_Comm comm, std::filesystem::path dir)
    : comm_(comm), dir_(std::move(dir)), h5_path_(dir_ / kH5Name), xdmf_path_(dir_ / kXdmfName)
{
    MPI_Comm_rank(comm_, &rank_);
    // We report HDF5 errors ourselves (with the path), once, in the exception message.
    H5Eset_auto2(H5E_DEFAULT, nullptr, nullptr);
}

void SnapshotWriter::write(std::int64_t step, double time, const ParticleStore& p,
                           const BondStore& b)
{
    if (step < 0)
    {
        throw std::runtime_error(
            fmt::format("snapshot '{}': negative step {}", h5_path_.string(), step));
    }
    if (!all_ranks_ok(comm_, particle_store_ok(p) && bond_store_ok(b)))
    {
        throw std::runtime_error("snapshot '" + h5_path_.string() +
                                 "': particle or bond arrays shorter than their count");
    }
    const LocalOrder order = local_order(p, b);
    const RowTable table(gather_all_gids(comm_, local_entries(p, b, order), h5_path_), h5_path_);
    const RowSelection ps = particle_rows(p, order, table);
    const BondRows bonds = bond_rows(comm_, b, order, table, h5_path_);
    {
        h5::File file = open_file(comm_, h5_path_, !file_created_);
        file_created_ = true;
        const std::string name = group_name(step);
        h5::Group group = fresh_group(file.get(), name, h5_path_);
        write_scalar_attribute(group.get(), "time", H5T_IEEE_F64LE, H5T_NATIVE_DOUBLE, &time,
                               h5_path_);
        write_scalar_attribute(group.get(), "step", H5T_STD_I64LE, H5T_NATIVE_INT64, &step,
                               h5_path_);
        const h5::PropList dxpl = collective_transfer(h5_path_);
        write_particles(group.get(), p, order.particles, ps, dxpl.get(), h5_path_);
        write_bonds(group.get(), b, order.bonds, bonds.connectivity, bonds.rows, dxpl.get(),
                    h5_path_);
        check(group.close(), "close group " + name, h5_path_);
        check(H5Fflush(file.get(), H5F_SCOPE_GLOBAL), "flush file", h5_path_);
        check(file.close(), "close file", h5_path_);
    }
    steps_[step] = StepInfo{time, ps.global, bonds.rows.global};
    write_xdmf();
}

void SnapshotWriter::resume(std::int64_t after_step)
{
    std::string error;
    std::optional<std::vector<KeptStep>> kept;
    if (rank_ == 0)
    {
        try
        {
            kept = resume_file(h5_path_, after_step);
        }
        catch (const std::exception& e)
        {
            // Never empty: an empty message would read as success on the other ranks.
            error = *e.what() != '\0' ? e.what() : "cannot resume '" + h5_path_.string() + "'";
        }
    }
    // Only rank 0 reads the file; it tells the others so that every rank throws or none does.
    error = h5::broadcastText(comm_, std::move(error));
    if (!error.empty())
    {
        throw std::runtime_error(error);
    }
    kept = broadcast_kept(comm_, std::move(kept));
    if (!kept)
    {
        return; // no file yet: the next write creates it
    }
    steps_.clear();
    for (const KeptStep& k : *kept)
    {
        steps_[k.step] = StepInfo{k.time, k.n_particles, k.n_bonds};
    }
    file_created_ = true;
    write_xdmf();
}

void SnapshotWriter::write_xdmf() const
{
    std::string error;
    if (rank_ == 0)
    {
        std::string xml = "<?xml version=\"1.0\" ?>\n"
                          "<!DOCTYPE Xdmf SYSTEM \"Xdmf.dtd\" []>\n"
                          "<Xdmf Version=\"3.0\" xmlns:xi=\"http://www.w3.org/2001/XInclude\">\n"
                          "  <Domain>\n"
                          "    <Grid Name=\"snapshots\" GridType=\"Collection\" "
                          "CollectionType=\"Temporal\">\n";
        for (const auto& [step, info] : steps_)
        {
            xml += step_grid(step, info.time, info.n_particles, info.n_bonds);
        }
        xml += "    </Grid>\n  </Domain>\n</Xdmf>\n";
        try
        {
            write_text_atomically(xdmf_path_, xml);
        }
        catch (const std::exception& e)
        {
            error = e.what();
        }
    }
    // Only rank 0 touches the file; tell the others so that every rank throws or none does.
    int failed = error.empty() ? 0 : 1;
    MPI_Bcast(&failed, 1, MPI_INT, 0, comm_);
    if (failed != 0)
    {
        throw std::runtime_error(
            rank_ == 0 ? error : "rank 0 could not write '" + xdmf_path_.string() + "'");
    }
}

} // namespace stalkdem
