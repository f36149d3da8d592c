#include "deck/body_deck.hpp"

#include "mesh_io/fixtures.hpp"
#include "mesh_io/stl_io.hpp"
#include "mesh_io/surface_contacts.hpp"

#include <Eigen/Geometry>
#include <fmt/format.h>
#include <spdlog/spdlog.h>

#include <numbers>
#include <stdexcept>

namespace stalkdem::deck
{

namespace
{

constexpr double kDegree = std::numbers::pi / 180.0;

double unitScale(const DeckTable& t)
{
    const std::string unit = t.choice("unit", {"m", "cm", "mm", "um"}, "m");
    return unit == "m" ? 1.0 : unit == "cm" ? 1e-2 : unit == "mm" ? 1e-3 : 1e-6;
}

/// One [[bodies.meshes]] entry: file, unit, then a rotation about an axis through the origin
/// and a translation (in that order).
mesh::TriangleMesh readMesh(const DeckTable& t, const std::filesystem::path& base_dir)
{
    mesh::StlOptions opt;
    const std::filesystem::path file = base_dir / t.string("file");
    opt.scale = unitScale(t);
    const Vec3 axis = t.vec3("rotate_axis", Vec3::UnitZ());
    if (axis.norm() == 0.0)
        t.fail("rotate_axis", "expected a non-zero axis");
    const double angle = t.number("rotate_deg", 0.0) * kDegree;
    opt.transform = Eigen::Translation3d(t.lengthVec3("translate", Vec3::Zero())) *
                    Eigen::AngleAxisd(angle, axis.normalized());
    t.finish();
    try
    {
        return mesh::readStl(file, opt);
    }
    catch (const InputError& e)
    {
        t.fail("file", e.what()); // the deck line that named the file, then the STL problem
    }
}

void append(mesh::TriangleMesh& into, const mesh::TriangleMesh& m)
{
    const auto base = static_cast<std::uint32_t>(into.vertices.size());
    into.vertices.insert(into.vertices.end(), m.vertices.begin(), m.vertices.end());
    for (auto f : m.faces)
        into.faces.push_back({f[0] + base, f[1] + base, f[2] + base});
    into.name += (into.name.empty() ? "" : "+") + m.name;
}

mesh::VelocitySchedule readSchedule(const DeckTable& t)
{
    mesh::VelocitySchedule s;
    const bool constant = t.has("velocity"), table = t.has("velocity_table");
    if (constant == table)
        t.fail(constant ? "velocity_table" : "",
               "a translating body needs exactly one of 'velocity' (m/s) or "
               "'velocity_table' (rows [t, vx, vy, vz])");
    if (constant)
    {
        s.time = {0.0};
        s.velocity = {t.vec3("velocity")};
        return s;
    }
    for (const auto& row : t.rows("velocity_table", 4))
    {
        if (!s.time.empty() && !(row[0] > s.time.back()))
            t.fail("velocity_table", fmt::format("times must increase strictly; {} s follows {} s",
                                                 row[0], s.time.back()));
        s.time.push_back(row[0]);
        s.velocity.emplace_back(row[1], row[2], row[3]);
    }
    return s;
}

Vec3 readAxis(const DeckTable& t)
{
    const Vec3 a = t.vec3("axis");
    if (a.norm() == 0.0)
        t.fail("axis", "expected a non-zero axis direction");
    return a.normalized();
}

/// Mass data from a uniform solid: the body's meshes must close a volume.
void massFromDensity(const DeckTable& t, const mesh::TriangleMesh& shape, mesh::BodyMotion& m)
{
    if (t.has("mass") || t.has("moment_of_inertia") || t.has("center_of_mass"))
        t.fail("density", "give either 'density' (mass data from the closed mesh) or 'mass', "
                          "'moment_of_inertia' and 'center_of_mass', not both");
    const double rho = t.number("density");
    t.checked("density", rho, rho > 0, "a density > 0 kg/m^3");
    const mesh::MeshTopology topo(shape);
    for (std::uint32_t f = 0; f < shape.faces.size(); ++f)
        for (unsigned k = 0; k < 3; ++k)
            if (topo.edgeFaces(f, k) != 2)
                t.fail("density", fmt::format("the meshes of this body do not close a volume "
                                              "(an edge of triangle {} belongs to {} triangles, "
                                              "expected 2); give mass data instead",
                                              f, topo.edgeFaces(f, k)));
    const mesh::MassProperties mp = mesh::massProperties(shape, rho);
    if (!(mp.volume > 0))
        t.fail("density", "the enclosed volume is not positive: are the normals inward?");
    m.mass = mp.mass;
    m.center_of_mass = mp.centroid;
    m.inertia = mp.momentAbout(m.axis_point, m.axis);
    spdlog::debug("body mass data from density {} kg/m^3: mass {:.6g} kg, centre of mass ({:.6g}, "
                  "{:.6g}, {:.6g}) m, moment of inertia about the axis {:.6g} kg m^2",
                  rho, m.mass, m.center_of_mass.x(), m.center_of_mass.y(), m.center_of_mass.z(),
                  m.inertia);
}

/// Mass data, required for a pivot and optional elsewhere (then only for the energy columns).
void readMassData(const DeckTable& t, const mesh::TriangleMesh& shape, mesh::BodyMotion& m,
                  bool required)
{
    if (t.has("density"))
        return massFromDensity(t, shape, m);
    if (!required && !t.has("mass") && !t.has("moment_of_inertia"))
        return;
    const double mass = required ? t.number("mass") : t.number("mass", 0.0);
    m.mass = t.checked("mass", mass, required ? mass > 0 : mass >= 0, "a mass > 0 kg");
    const double inertia = t.number("moment_of_inertia");
    m.inertia = t.checked("moment_of_inertia", inertia, inertia > 0,
                          "a moment of inertia about the axis > 0 kg m^2");
    m.center_of_mass = t.lengthVec3("center_of_mass", m.axis_point);
}

mesh::BodyMotion readMotion(const DeckTable& t, const std::map<std::string, int>& body_index,
                            const mesh::TriangleMesh& shape)
{
    mesh::BodyMotion m;
    const std::string kind =
        t.choice("motion", {"fixed", "translation", "rotation", "pivot"}, "fixed");
    if (kind == "translation")
    {
        m.kind = mesh::MotionKind::kTranslation;
        m.velocity = readSchedule(t);
        readMassData(t, shape, m, false);
        return m;
    }
    if (kind == "fixed")
        return m;
    m.axis_point = t.lengthVec3("axis_point");
    m.axis = readAxis(t);
    if (kind == "rotation")
    {
        m.kind = mesh::MotionKind::kRotation;
        m.omega = t.number("rpm") * 2.0 * std::numbers::pi / 60.0;
        const double ramp = t.number("ramp_time", 0.0);
        m.ramp_time = t.checked("ramp_time", ramp, ramp >= 0, "a ramp time >= 0 s");
        readMassData(t, shape, m, false);
        return m;
    }
    m.kind = mesh::MotionKind::kPivot;
    readMassData(t, shape, m, true);
    m.angle0 = t.number("angle_deg", 0.0) * kDegree;
    m.omega0 = t.number("angular_velocity", 0.0);
    if (t.has("parent"))
    {
        const std::string parent = t.string("parent");
        const auto it = body_index.find(parent);
        if (it == body_index.end())
            t.fail("parent", fmt::format("no earlier [[bodies]] entry is named \"{}\"", parent));
        m.parent = it->second;
    }
    return m;
}

} // namespace

void readBodies(const DeckTable& root, Setup& setup,
                const std::map<std::string, int>& material_index,
                const std::filesystem::path& base_dir)
{
    std::map<std::string, int> body_index;
    for (const auto& t : root.tables("bodies"))
    {
        mesh::BodySpec b;
        b.name = t.string("name");
        if (b.name.empty() ||
            b.name.find_first_not_of("abcdefghijklmnopqrstuvwxyzABCDEFGHIJKLMNOPQRSTUVWXYZ"
                                     "0123456789_-") != std::string::npos)
            t.fail("name", "expected letters, digits, '_' or '-' (it names output columns)");
        if (body_index.count(b.name))
            t.fail("name", fmt::format("another body is named \"{}\"", b.name));
        const std::string material = t.string("material");
        const auto mat = material_index.find(material);
        if (mat == material_index.end())
            t.fail("material",
                   fmt::format("unknown material \"{}\"; define it in [[materials]]", material));
        b.material = mat->second;
        b.youngs_modulus = setup.materials[b.material].youngs_modulus;
        b.poisson_ratio = setup.materials[b.material].poisson_ratio;
        const auto meshes = t.tables("meshes");
        if (meshes.empty())
            t.fail("meshes", "a body needs at least one [[bodies.meshes]] entry with a 'file'");
        for (const auto& m : meshes)
            append(b.mesh, readMesh(m, base_dir));
        b.motion = readMotion(t, body_index, b.mesh);
        t.string("source", "");
        t.finish();
        body_index[b.name] = static_cast<int>(setup.bodies.size());
        setup.bodies.push_back(std::move(b));
        // Checked per body so that a message points at the table that is wrong.
        try
        {
            mesh::BodySystem::validate(setup.bodies, setup.bodies.size() - 1);
        }
        catch (const std::invalid_argument& e)
        {
            t.fail("motion", e.what());
        }
    }
}

} // namespace stalkdem::deck
