#include "io/body_writer.hpp"

#include "io/csv_writer.hpp"
#include "io/h5_handles.hpp"
#include "io/resume_support.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <array>
#include <cstddef>
#include <cstdint>
#include <exception>
#include <filesystem>
#include <map>
#include <stdexcept>
#include <string>
#include <string_view>
#include <system_error>
#include <unordered_set>
#include <utility>
#include <vector>

namespace stalkdem
{
namespace
{

constexpr const char* kH5Name = "bodies.h5";
constexpr const char* kXdmfName = "bodies.xdmf";

/// Same naming as the particle snapshots, so that step groups of the two files pair up.
using h5::step_group_name;

/// A name that is safe as an HDF5 link name ('/' and a leading '.' are path syntax), inside
/// the XDMF "file:/path" text (':') and as an XML attribute value ('<', '&', '"').
std::string safe_name(const std::string& name)
{
    std::string out;
    out.reserve(name.size());
    for (const char c : name)
    {
        const bool plain = (c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') ||
                           (c >= '0' && c <= '9') || c == '_' || c == '-' || c == '.';
        out += plain ? c : '_';
    }
    if (out.empty())
    {
        out = "body";
    }
    if (out.front() == '.')
    {
        out.front() = '_';
    }
    return out;
}

std::vector<std::string> unique_group_names(const mesh::BodySystem& bodies)
{
    std::vector<std::string> names;
    std::unordered_set<std::string> taken;
    for (std::size_t b = 0; b < bodies.size(); ++b)
    {
        std::string name = safe_name(bodies.spec(b).name);
        while (taken.contains(name))
        {
            name += fmt::format("_{}", b);
        }
        taken.insert(name);
        names.push_back(std::move(name));
    }
    return names;
}

// ---------------------------------------------------------------------------------------------
// HDF5 helpers. Each throws std::runtime_error with the file path on failure.

using h5::check;
using h5::checked;

/// Only rank 0 opens the file, so the default (serial) driver is used even though the library
/// is the parallel build.
h5::File open_file(const std::filesystem::path& path, bool create)
{
    if (create)
    {
        return checked<h5::File>(H5Fcreate(path.c_str(), H5F_ACC_TRUNC, H5P_DEFAULT, H5P_DEFAULT),
                                 "create file", path);
    }
    return checked<h5::File>(H5Fopen(path.c_str(), H5F_ACC_RDWR, H5P_DEFAULT), "reopen file", path);
}

h5::Group create_group(hid_t parent, const std::string& name, const std::filesystem::path& path)
{
    return checked<h5::Group>(
        H5Gcreate2(parent, name.c_str(), H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT),
        "create group " + name, path);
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
    return create_group(file, name, path);
}

/// Attribute of rank 0 (dims empty) or of the given shape, float64.
void write_double_attribute(hid_t obj, const char* name, const std::vector<hsize_t>& dims,
                            const double* values, const std::filesystem::path& path)
{
    auto space = checked<h5::Dataspace>(
        dims.empty() ? H5Screate(H5S_SCALAR)
                     : H5Screate_simple(static_cast<int>(dims.size()), dims.data(), nullptr),
        "create dataspace", path);
    auto attr = checked<h5::Attribute>(
        H5Acreate2(obj, name, H5T_IEEE_F64LE, space.get(), H5P_DEFAULT, H5P_DEFAULT),
        std::string("create attribute ") + name, path);
    check(H5Awrite(attr.get(), H5T_NATIVE_DOUBLE, values), std::string("write attribute ") + name,
          path);
}

void write_vec3_attribute(hid_t obj, const char* name, const Vec3& v,
                          const std::filesystem::path& path)
{
    const std::array<double, 3> values{v.x(), v.y(), v.z()};
    write_double_attribute(obj, name, {3}, values.data(), path);
}

void write_int64_attribute(hid_t obj, const char* name, std::int64_t value,
                           const std::filesystem::path& path)
{
    auto space = checked<h5::Dataspace>(H5Screate(H5S_SCALAR), "create dataspace", path);
    auto attr = checked<h5::Attribute>(
        H5Acreate2(obj, name, H5T_STD_I64LE, space.get(), H5P_DEFAULT, H5P_DEFAULT),
        std::string("create attribute ") + name, path);
    check(H5Awrite(attr.get(), H5T_NATIVE_INT64, &value), std::string("write attribute ") + name,
          path);
}

/// Fixed-length string attribute, as in snapshots.h5 (h5py reads it as bytes).
void write_string_attribute(hid_t obj, const char* name, std::string_view value,
                            const std::filesystem::path& path)
{
    auto type = checked<h5::Datatype>(H5Tcopy(H5T_C_S1), "copy string type", path);
    check(H5Tset_size(type.get(), value.empty() ? 1 : value.size()), "size string type", path);
    check(H5Tset_strpad(type.get(), H5T_STR_NULLPAD), "pad string type", path);
    const std::string buffer(value.empty() ? std::string(1, '\0') : std::string(value));
    auto space = checked<h5::Dataspace>(H5Screate(H5S_SCALAR), "create dataspace", path);
    auto attr = checked<h5::Attribute>(
        H5Acreate2(obj, name, type.get(), space.get(), H5P_DEFAULT, H5P_DEFAULT),
        std::string("create attribute ") + name, path);
    check(H5Awrite(attr.get(), type.get(), buffer.data()), std::string("write attribute ") + name,
          path);
}

/// A rows x 3 dataset written in one go (contiguous layout: a body mesh is small).
void write_rows3(hid_t group, const char* name, hid_t file_type, hid_t mem_type, std::size_t rows,
                 const void* data, const char* units, const std::filesystem::path& path)
{
    const std::array<hsize_t, 2> dims{static_cast<hsize_t>(rows), 3};
    auto space =
        checked<h5::Dataspace>(H5Screate_simple(2, dims.data(), nullptr), "create dataspace", path);
    auto dset = checked<h5::Dataset>(
        H5Dcreate2(group, name, file_type, space.get(), H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT),
        std::string("create dataset ") + name, path);
    if (rows > 0)
    {
        check(H5Dwrite(dset.get(), mem_type, H5S_ALL, H5S_ALL, H5P_DEFAULT, data),
              std::string("write dataset ") + name, path);
    }
    if (units != nullptr)
    {
        write_string_attribute(dset.get(), "units", units, path);
    }
}

std::vector<double> flatten(const std::vector<Vec3>& v)
{
    std::vector<double> out;
    out.reserve(3 * v.size());
    for (const Vec3& x : v)
    {
        out.insert(out.end(), {x.x(), x.y(), x.z()});
    }
    return out;
}

std::vector<double> world_vertices(const mesh::BodySystem& bodies, std::size_t b)
{
    const mesh::Pose& pose = bodies.pose(b);
    const auto& ref = bodies.spec(b).mesh.vertices;
    std::vector<double> out;
    out.reserve(3 * ref.size());
    for (const Vec3& x : ref)
    {
        const Vec3 w = pose.apply(x);
        out.insert(out.end(), {w.x(), w.y(), w.z()});
    }
    return out;
}

void write_meshes(hid_t file, const mesh::BodySystem& bodies, const std::vector<std::string>& names,
                  const std::filesystem::path& path)
{
    h5::Group root = create_group(file, "mesh", path);
    for (std::size_t b = 0; b < bodies.size(); ++b)
    {
        const mesh::TriangleMesh& m = bodies.spec(b).mesh;
        h5::Group group = create_group(root.get(), names[b], path);
        write_string_attribute(group.get(), "name", bodies.spec(b).name, path);
        std::vector<std::int64_t> faces;
        faces.reserve(3 * m.faces.size());
        for (const auto& f : m.faces)
        {
            faces.insert(faces.end(),
                         {static_cast<std::int64_t>(f[0]), static_cast<std::int64_t>(f[1]),
                          static_cast<std::int64_t>(f[2])});
        }
        write_rows3(group.get(), "faces", H5T_STD_I64LE, H5T_NATIVE_INT64, m.faces.size(),
                    faces.data(), nullptr, path);
        const auto ref = flatten(m.vertices);
        write_rows3(group.get(), "reference_vertices", H5T_IEEE_F64LE, H5T_NATIVE_DOUBLE,
                    m.vertices.size(), ref.data(), "m", path);
        check(group.close(), "close group mesh/" + names[b], path);
    }
    check(root.close(), "close group mesh", path);
}

void write_body_state(hid_t step_group, const mesh::BodySystem& bodies, std::size_t b,
                      const std::string& name, const std::filesystem::path& path)
{
    h5::Group group = create_group(step_group, name, path);
    const mesh::BodyReport r = bodies.report(b);
    write_double_attribute(group.get(), "angle", {}, &r.angle, path);
    write_double_attribute(group.get(), "angular_velocity", {}, &r.angular_velocity, path);
    write_vec3_attribute(group.get(), "force", r.force, path);
    write_vec3_attribute(group.get(), "torque", r.torque, path);
    write_double_attribute(group.get(), "torque_axis", {}, &r.torque_axis, path);
    write_vec3_attribute(group.get(), "displacement", r.displacement, path);
    const mesh::Pose& pose = bodies.pose(b);
    std::array<double, 9> rotation{};
    for (std::size_t i = 0; i < 3; ++i)
    {
        for (std::size_t j = 0; j < 3; ++j)
        {
            rotation[3 * i + j] = pose.rotation(static_cast<Eigen::Index>(i),
                                                static_cast<Eigen::Index>(j)); // row-major
        }
    }
    write_double_attribute(group.get(), "rotation", {3, 3}, rotation.data(), path);
    write_vec3_attribute(group.get(), "translation", pose.translation, path);
    const auto vertices = world_vertices(bodies, b);
    write_rows3(group.get(), "vertices", H5T_IEEE_F64LE, H5T_NATIVE_DOUBLE,
                bodies.spec(b).mesh.vertices.size(), vertices.data(), "m", path);
    check(group.close(), "close group " + name, path);
}

// ---------------------------------------------------------------------------------------------
// XDMF text (same conventions as snapshots.xdmf: XDMF 3, one HDF DataItem per dataset)

std::string data_item(std::size_t rows, const char* type, const std::string& dataset)
{
    return fmt::format("<DataItem Dimensions=\"{} 3\" NumberType=\"{}\" Precision=\"8\" "
                       "Format=\"HDF\">{}:{}</DataItem>",
                       rows, type, kH5Name, dataset);
}

/// One body at one step: its faces (shared by all steps) over that step's vertices.
std::string body_grid(const std::string& name, const std::string& step_group, std::size_t n_v,
                      std::size_t n_f)
{
    return fmt::format("        <Grid Name=\"{0}\" GridType=\"Uniform\">\n"
                       "          <Topology TopologyType=\"Triangle\" NumberOfElements=\"{1}\" "
                       "NodesPerElement=\"3\">\n"
                       "            {2}\n"
                       "          </Topology>\n"
                       "          <Geometry GeometryType=\"XYZ\">\n"
                       "            {3}\n"
                       "          </Geometry>\n"
                       "        </Grid>\n",
                       name, n_f, data_item(n_f, "Int", "/mesh/" + name + "/faces"),
                       data_item(n_v, "Float", "/" + step_group + "/" + name + "/vertices"));
}

// ---------------------------------------------------------------------------------------------
// Resume: reading back what an earlier run left in bodies.h5 (rank 0)

/// What this writer would have written per body: the checks of a file to resume compare to it.
struct BodyLayout
{
    const std::vector<std::string>& names;
    const std::vector<std::size_t>& n_vertices;
    const std::vector<std::size_t>& n_faces;
};

/// What a file to resume must be, for the messages.
constexpr const char* kFileKind = "body file for these bodies";

std::runtime_error not_ours(const std::filesystem::path& path, const std::string& why)
{
    return h5::notOurs(path, kFileKind, why);
}

/// Child group \p name of \p parent (\p where: its full name); a missing one means not ours.
h5::Group open_child(hid_t parent, const std::string& name, const std::string& where,
                     const std::filesystem::path& path)
{
    const htri_t exists = H5Lexists(parent, name.c_str(), H5P_DEFAULT);
    check(exists, "look up " + where, path);
    if (exists == 0)
    {
        throw not_ours(path, "no " + where);
    }
    return checked<h5::Group>(H5Gopen2(parent, name.c_str(), H5P_DEFAULT), "open " + where, path);
}

/// Throws unless dataset \p name of \p group is rows x 3: the XDMF index states that shape.
void expect_rows3(hid_t group, const char* name, std::size_t rows, const std::string& where,
                  const std::filesystem::path& path)
{
    const std::string what = where + "/" + name;
    const htri_t exists = H5Lexists(group, name, H5P_DEFAULT);
    check(exists, "look up " + what, path);
    if (exists == 0)
    {
        throw not_ours(path, "no " + what);
    }
    auto dset = checked<h5::Dataset>(H5Dopen2(group, name, H5P_DEFAULT), "open " + what, path);
    auto space = checked<h5::Dataspace>(H5Dget_space(dset.get()), "read " + what, path);
    std::array<hsize_t, 2> dims{};
    const bool two_d = H5Sget_simple_extent_ndims(space.get()) == 2;
    if (!two_d || H5Sget_simple_extent_dims(space.get(), dims.data(), nullptr) < 0 ||
        dims != std::array<hsize_t, 2>{rows, 3})
    {
        throw not_ours(path, fmt::format("{} is not {} x 3", what, rows));
    }
}

/// Throws unless /mesh holds exactly the bodies of \p layout with their face and vertex counts:
/// a resumed file keeps its /mesh, which must fit the bodies written from now on.
void check_meshes(hid_t file, const BodyLayout& layout, const std::filesystem::path& path)
{
    const h5::Group mesh = open_child(file, "mesh", "/mesh", path);
    const std::size_t stored = h5::link_names(mesh.get(), path).size();
    if (stored != layout.names.size())
    {
        throw not_ours(path, fmt::format("/mesh holds {} bodies, the writer has {}", stored,
                                         layout.names.size()));
    }
    for (std::size_t b = 0; b < layout.names.size(); ++b)
    {
        const std::string where = "/mesh/" + layout.names[b];
        const h5::Group group = open_child(mesh.get(), layout.names[b], where, path);
        expect_rows3(group.get(), "faces", layout.n_faces[b], where, path);
        expect_rows3(group.get(), "reference_vertices", layout.n_vertices[b], where, path);
    }
}

/// Time of a step group to keep, after checking what the XDMF index will point to in it.
double kept_step_time(hid_t file, const std::string& name, std::int64_t step,
                      const BodyLayout& layout, const std::filesystem::path& path)
{
    const std::string where = "/" + name;
    const h5::Group group = open_child(file, name, where, path);
    const auto stored = h5::readScalarAttribute<std::int64_t>(group.get(), "step", H5T_NATIVE_INT64,
                                                              where, path, kFileKind);
    if (stored != step)
    {
        throw not_ours(path, fmt::format("{}@step is {}", where, stored));
    }
    for (std::size_t b = 0; b < layout.names.size(); ++b)
    {
        const std::string body = where + "/" + layout.names[b];
        const h5::Group state = open_child(group.get(), layout.names[b], body, path);
        expect_rows3(state.get(), "vertices", layout.n_vertices[b], body, path);
    }
    return h5::readScalarAttribute<double>(group.get(), "time", H5T_NATIVE_DOUBLE, where, path,
                                           kFileKind);
}

/// The step groups of a file to resume: those to keep (step -> time, checked) and those to
/// delete (after the restart step).
struct StepSplit
{
    std::map<std::int64_t, double> kept;
    std::vector<std::string> dropped;
};

StepSplit split_steps(hid_t file, const std::vector<std::string>& links, std::int64_t after_step,
                      const BodyLayout& layout, const std::filesystem::path& path)
{
    StepSplit split;
    for (const std::string& name : links)
    {
        if (name == "mesh")
        {
            continue;
        }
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
            split.kept[step] = kept_step_time(file, name, step, layout, path);
        }
    }
    return split;
}

} // namespace

// ---------------------------------------------------------------------------------------------

BodyWriter::BodyWriter(MPI_Comm comm, const std::filesystem::path& dir,
                       const mesh::BodySystem& bodies)
    : comm_(comm), h5_path_(dir / kH5Name), xdmf_path_(dir / kXdmfName),
      names_(unique_group_names(bodies))
{
    MPI_Comm_rank(comm_, &rank_);
    for (std::size_t b = 0; b < bodies.size(); ++b)
    {
        n_vertices_.push_back(bodies.spec(b).mesh.vertices.size());
        n_faces_.push_back(bodies.spec(b).mesh.faces.size());
    }
    // We report HDF5 errors ourselves (with the path), once, in the exception message.
    H5Eset_auto2(H5E_DEFAULT, nullptr, nullptr);
}

void BodyWriter::write(std::int64_t step, double time, const mesh::BodySystem& bodies)
{
    std::string error;
    if (rank_ == 0)
    {
        try
        {
            write_on_root(step, time, bodies);
        }
        catch (const std::exception& e)
        {
            error = e.what();
            if (error.empty())
            {
                error = "body output '" + h5_path_.string() + "' failed";
            }
        }
    }
    // Only rank 0 touches the files; it tells the others so that every rank throws or none.
    error = h5::broadcastText(comm_, std::move(error));
    if (!error.empty())
    {
        throw std::runtime_error(error);
    }
}

void BodyWriter::write_on_root(std::int64_t step, double time, const mesh::BodySystem& bodies)
{
    if (step < 0)
    {
        throw std::runtime_error(
            fmt::format("body output '{}': negative step {}", h5_path_.string(), step));
    }
    if (bodies.size() != names_.size())
    {
        throw std::runtime_error(fmt::format("body output '{}': {} bodies, the writer was made "
                                             "for {}",
                                             h5_path_.string(), bodies.size(), names_.size()));
    }
    for (std::size_t b = 0; b < bodies.size(); ++b)
    {
        const mesh::TriangleMesh& m = bodies.spec(b).mesh;
        if (m.vertices.size() != n_vertices_[b] || m.faces.size() != n_faces_[b])
        {
            throw std::runtime_error(fmt::format(
                "body output '{}': body \"{}\" now has {} vertices and {} faces, the writer was "
                "made for {} and {}",
                h5_path_.string(), bodies.spec(b).name, m.vertices.size(), m.faces.size(),
                n_vertices_[b], n_faces_[b]));
        }
        for (const auto& f : m.faces)
        {
            if (f[0] >= m.vertices.size() || f[1] >= m.vertices.size() || f[2] >= m.vertices.size())
            {
                throw std::runtime_error(
                    fmt::format("body output '{}': body \"{}\" has a face on vertex {} of {}",
                                h5_path_.string(), bodies.spec(b).name,
                                std::max({f[0], f[1], f[2]}), m.vertices.size()));
            }
        }
    }
    if (bodies.size() == 0)
    {
        return;
    }
    {
        h5::File file = open_file(h5_path_, !file_created_);
        if (!file_created_)
        {
            write_meshes(file.get(), bodies, names_, h5_path_);
        }
        const std::string name = step_group_name(step);
        h5::Group group = fresh_group(file.get(), name, h5_path_);
        write_double_attribute(group.get(), "time", {}, &time, h5_path_);
        write_int64_attribute(group.get(), "step", step, h5_path_);
        for (std::size_t b = 0; b < bodies.size(); ++b)
        {
            write_body_state(group.get(), bodies, b, names_[b], h5_path_);
        }
        check(group.close(), "close group " + name, h5_path_);
        check(file.close(), "close file", h5_path_);
        file_created_ = true; // only now: a failed first write truncates afresh next time
    }
    steps_[step] = time;
    write_xdmf();
}

void BodyWriter::resume(std::int64_t after_step)
{
    std::string error;
    if (rank_ == 0)
    {
        try
        {
            resume_on_root(after_step);
        }
        catch (const std::exception& e)
        {
            // Never empty: an empty message would read as success on the other ranks.
            error = *e.what() != '\0' ? e.what() : "cannot resume '" + h5_path_.string() + "'";
        }
    }
    // Only rank 0 touches the files; it tells the others so that every rank throws or none.
    error = h5::broadcastText(comm_, std::move(error));
    if (!error.empty())
    {
        throw std::runtime_error(error);
    }
}

void BodyWriter::resume_on_root(std::int64_t after_step)
{
    std::error_code ec;
    if (names_.empty() || !std::filesystem::exists(h5_path_, ec))
    {
        return;
    }
    auto file = checked<h5::File>(H5Fopen(h5_path_.c_str(), H5F_ACC_RDWR, H5P_DEFAULT),
                                  "open file to resume", h5_path_);
    const std::vector<std::string> links = h5::link_names(file.get(), h5_path_);
    if (links.empty())
    {
        return; // killed inside its first write: the next write truncates it, losing nothing
    }
    const BodyLayout layout{names_, n_vertices_, n_faces_};
    check_meshes(file.get(), layout, h5_path_);
    StepSplit split = split_steps(file.get(), links, after_step, layout, h5_path_);
    // Everything is checked before this first change, so a file that is not ours stays intact.
    // HDF5 does not reclaim the space of deleted groups: the file keeps its size (h5repack
    // would shrink it). That is harmless, and cheaper than copying the kept steps to a new file.
    for (const std::string& name : split.dropped)
    {
        check(H5Ldelete(file.get(), name.c_str(), H5P_DEFAULT), "delete group " + name, h5_path_);
    }
    check(file.close(), "close file", h5_path_);
    steps_ = std::move(split.kept);
    file_created_ = true;
    write_xdmf();
}

void BodyWriter::write_xdmf() const
{
    std::string xml = "<?xml version=\"1.0\" ?>\n"
                      "<!DOCTYPE Xdmf SYSTEM \"Xdmf.dtd\" []>\n"
                      "<Xdmf Version=\"3.0\" xmlns:xi=\"http://www.w3.org/2001/XInclude\">\n"
                      "  <Domain>\n"
                      "    <Grid Name=\"bodies\" GridType=\"Collection\" "
                      "CollectionType=\"Temporal\">\n";
    for (const auto& [step, time] : steps_)
    {
        const std::string group = step_group_name(step);
        xml += fmt::format(
            "      <Grid Name=\"{}\" GridType=\"Collection\" CollectionType=\"Spatial\">\n"
            "        <Time Value=\"{}\"/>\n",
            group, time);
        for (std::size_t b = 0; b < names_.size(); ++b)
        {
            // ParaView's XDMF (2) reader fails on zero-sized HDF5 DataItems: leave such out.
            if (n_vertices_[b] > 0 && n_faces_[b] > 0)
            {
                xml += body_grid(names_[b], group, n_vertices_[b], n_faces_[b]);
            }
        }
        xml += "      </Grid>\n";
    }
    xml += "    </Grid>\n  </Domain>\n</Xdmf>\n";
    try
    {
        io::writeFileAtomically(xdmf_path_, xml);
    }
    catch (const std::exception& e)
    {
        throw std::runtime_error("body index '" + xdmf_path_.string() + "': " + e.what());
    }
}

} // namespace stalkdem
