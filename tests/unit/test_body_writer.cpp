/// \file
/// BodyWriter: what lands in bodies.h5 (read back with the HDF5 C API) and in the XDMF index.
/// Two small bodies: a tetrahedron spinning about a vertical axis at a known rate and a fixed
/// square plate. Expected world vertices are computed here from the rotation formula, not by
/// the body system. Runs on any number of ranks (mpiexec -n 2 ...): only rank 0 writes, all
/// ranks must return or throw alike. Set STALKDEM_KEEP_TEST_OUTPUT=1 to keep the files.

#include "io/body_writer.hpp"
#include "io/h5_handles.hpp"

#include <gtest/gtest.h>
#include <hdf5.h>
#include <mpi.h>

#include <array>
#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <iterator>
#include <memory>
#include <string>
#include <utility>
#include <vector>

namespace
{

using stalkdem::BodyWriter;
using stalkdem::Vec3;
namespace mesh = stalkdem::mesh;

/// gtest_main owns main(), so MPI is started and stopped around all tests by an environment.
class MpiEnvironment : public ::testing::Environment
{
  public:
    void SetUp() override
    {
        int initialized = 0;
        MPI_Initialized(&initialized);
        if (initialized == 0)
        {
            MPI_Init(nullptr, nullptr);
            owns_mpi_ = true;
        }
    }
    void TearDown() override
    {
        int finalized = 0;
        MPI_Finalized(&finalized);
        if (owns_mpi_ && finalized == 0)
        {
            MPI_Finalize();
        }
    }

  private:
    bool owns_mpi_ = false;
};

// gtest takes ownership of the environment.
[[maybe_unused]] ::testing::Environment* const kMpiEnvironment =
    ::testing::AddGlobalTestEnvironment(std::make_unique<MpiEnvironment>().release());

int world_rank()
{
    int rank = 0;
    MPI_Comm_rank(MPI_COMM_WORLD, &rank);
    return rank;
}

/// A temporary folder that all ranks share (rank 0 creates it and sends the name), removed
/// at the end unless STALKDEM_KEEP_TEST_OUTPUT is set.
class SharedTempDir
{
  public:
    explicit SharedTempDir(const std::string& tag)
    {
        std::string name;
        if (world_rank() == 0)
        {
            std::string tmpl =
                (std::filesystem::temp_directory_path() / ("stalkdem_" + tag + "_XXXXXX")).string();
            name = mkdtemp(tmpl.data()) != nullptr ? tmpl : std::string();
            std::cout << "[ output   ] " << tag << ": " << name << '\n';
        }
        int length = static_cast<int>(name.size());
        MPI_Bcast(&length, 1, MPI_INT, 0, MPI_COMM_WORLD);
        name.resize(static_cast<std::size_t>(length));
        MPI_Bcast(name.data(), length, MPI_CHAR, 0, MPI_COMM_WORLD);
        path_ = name;
    }
    ~SharedTempDir()
    {
        MPI_Barrier(MPI_COMM_WORLD);
        if (world_rank() == 0 && std::getenv("STALKDEM_KEEP_TEST_OUTPUT") == nullptr &&
            !path_.empty())
        {
            std::error_code ec;
            std::filesystem::remove_all(path_, ec);
        }
    }
    SharedTempDir(const SharedTempDir&) = delete;
    SharedTempDir& operator=(const SharedTempDir&) = delete;

    const std::filesystem::path& path() const { return path_; }

  private:
    std::filesystem::path path_;
};

// ---------------------------------------------------------------------------------------------
// The bodies

constexpr double kOmega = 3.0;                ///< rad/s, spin of the rotor about +z
const Vec3 kAxisPoint(0.1, 0.2, 0.0);         ///< m, a point on the rotor's axis
constexpr double kTol = 1e-12;                ///< m or rad: round-off of one 3x3 rotation
constexpr const char* kRotor = "rotor";       ///< group name of body 0
constexpr const char* kPlate = "fixed_plate"; ///< group name of body 1 ("fixed plate")

mesh::TriangleMesh tetrahedron()
{
    mesh::TriangleMesh m;
    m.name = "tetrahedron";
    m.vertices = {{0.15, 0.2, 0.0}, {0.1, 0.26, 0.01}, {0.05, 0.18, 0.02}, {0.11, 0.21, 0.07}};
    m.faces = {{0, 2, 1}, {0, 1, 3}, {1, 2, 3}, {2, 0, 3}};
    return m;
}

mesh::TriangleMesh square()
{
    mesh::TriangleMesh m;
    m.name = "square";
    m.vertices = {{-1.0, -1.0, -0.5}, {1.0, -1.0, -0.5}, {1.0, 1.0, -0.5}, {-1.0, 1.0, -0.5}};
    m.faces = {{0, 1, 2}, {0, 2, 3}};
    return m;
}

mesh::BodySystem two_bodies()
{
    mesh::BodySpec rotor;
    rotor.name = kRotor;
    rotor.mesh = tetrahedron();
    rotor.motion.kind = mesh::MotionKind::kRotation;
    rotor.motion.axis_point = kAxisPoint;
    rotor.motion.axis = Vec3::UnitZ();
    rotor.motion.omega = kOmega;
    mesh::BodySpec plate;
    plate.name = "fixed plate"; // the space must become '_' in the group name
    plate.mesh = square();
    return mesh::BodySystem({rotor, plate}, Vec3(0.0, 0.0, -9.81));
}

/// Rotor vertex at time t from the rotation about z through kAxisPoint by kOmega t.
Vec3 rotor_vertex(const Vec3& x, double t)
{
    const double c = std::cos(kOmega * t);
    const double s = std::sin(kOmega * t);
    const Vec3 r = x - kAxisPoint;
    return kAxisPoint + Vec3(c * r.x() - s * r.y(), s * r.x() + c * r.y(), r.z());
}

/// Known loads, different per step, so each step's attributes can be told apart.
std::vector<mesh::BodyLoad> loads_at(double t)
{
    std::vector<mesh::BodyLoad> loads(2);
    loads[0].force = Vec3(1.0, 2.0, 3.0) * (1.0 + t);
    loads[0].torque = Vec3(0.0, 0.0, -4.0) * (1.0 + t);
    loads[1].force = Vec3(0.0, 0.0, 5.0 + t);
    return loads;
}

void advance_to(mesh::BodySystem& bodies, double t)
{
    bodies.updatePoses(t);
    bodies.setLoads(loads_at(t), 1e-6);
}

// ---------------------------------------------------------------------------------------------
// Reading back (rank 0, after the writer closed the file)

template <class T>
std::vector<T> read_dataset(hid_t file, const std::string& name, hid_t mem_type,
                            std::vector<hsize_t>& dims)
{
    stalkdem::h5::Dataset dset{H5Dopen2(file, name.c_str(), H5P_DEFAULT)};
    if (!dset)
    {
        ADD_FAILURE() << "missing dataset " << name;
        dims.clear();
        return {};
    }
    stalkdem::h5::Dataspace space{H5Dget_space(dset.get())};
    dims.assign(static_cast<std::size_t>(H5Sget_simple_extent_ndims(space.get())), 0);
    H5Sget_simple_extent_dims(space.get(), dims.data(), nullptr);
    std::vector<T> values(static_cast<std::size_t>(H5Sget_simple_extent_npoints(space.get())));
    if (!values.empty())
    {
        EXPECT_GE(H5Dread(dset.get(), mem_type, H5S_ALL, H5S_ALL, H5P_DEFAULT, values.data()), 0)
            << name;
    }
    return values;
}

/// A float64 attribute of any shape, flattened (empty when missing).
std::vector<double> read_attribute(hid_t file, const std::string& object, const char* name)
{
    stalkdem::h5::Attribute attr{
        H5Aopen_by_name(file, object.c_str(), name, H5P_DEFAULT, H5P_DEFAULT)};
    if (!attr)
    {
        ADD_FAILURE() << "missing attribute " << object << " @" << name;
        return {};
    }
    stalkdem::h5::Dataspace space{H5Aget_space(attr.get())};
    std::vector<double> values(static_cast<std::size_t>(H5Sget_simple_extent_npoints(space.get())));
    EXPECT_GE(H5Aread(attr.get(), H5T_NATIVE_DOUBLE, values.data()), 0) << name;
    return values;
}

std::string read_string_attribute(hid_t file, const std::string& object, const char* name)
{
    stalkdem::h5::Attribute attr{
        H5Aopen_by_name(file, object.c_str(), name, H5P_DEFAULT, H5P_DEFAULT)};
    if (!attr)
    {
        return {};
    }
    stalkdem::h5::Datatype type{H5Aget_type(attr.get())};
    std::string text(H5Tget_size(type.get()), '\0');
    H5Aread(attr.get(), type.get(), text.data());
    return text;
}

std::string read_text(const std::filesystem::path& path)
{
    std::ifstream in(path);
    return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}

std::size_t count_of(const std::string& text, const std::string& what)
{
    std::size_t n = 0;
    for (auto pos = text.find(what); pos != std::string::npos; pos = text.find(what, pos + 1))
    {
        ++n;
    }
    return n;
}

void expect_vec3(const std::vector<double>& got, const Vec3& want, const std::string& what)
{
    ASSERT_EQ(got.size(), 3u) << what;
    for (int c = 0; c < 3; ++c)
    {
        EXPECT_NEAR(got[static_cast<std::size_t>(c)], want[c], kTol) << what << " component " << c;
    }
}

void expect_faces(hid_t file, const std::string& body, const mesh::TriangleMesh& m)
{
    std::vector<hsize_t> dims;
    const auto faces =
        read_dataset<std::int64_t>(file, "/mesh/" + body + "/faces", H5T_NATIVE_INT64, dims);
    ASSERT_EQ(dims, (std::vector<hsize_t>{m.faces.size(), 3}));
    for (std::size_t f = 0; f < m.faces.size(); ++f)
    {
        for (std::size_t c = 0; c < 3; ++c)
        {
            EXPECT_EQ(faces[3 * f + c], static_cast<std::int64_t>(m.faces[f][c]))
                << body << " face " << f;
        }
    }
}

/// Step group `step` holds time t: rotor turned by kOmega t, plate where it was, the loads.
void expect_step(const std::filesystem::path& h5, std::int64_t step, double t)
{
    stalkdem::h5::File file{H5Fopen(h5.c_str(), H5F_ACC_RDONLY, H5P_DEFAULT)};
    ASSERT_TRUE(file.valid()) << h5;
    const std::string group =
        "/step_" + std::string(10 - std::to_string(step).size(), '0') + std::to_string(step);
    ASSERT_EQ(read_attribute(file.get(), group, "time"), (std::vector<double>{t}));

    const auto loads = loads_at(t);
    const struct
    {
        const char* name;
        mesh::TriangleMesh ref;
        bool spins;
    } cases[] = {{kRotor, tetrahedron(), true}, {kPlate, square(), false}};
    for (std::size_t b = 0; b < 2; ++b)
    {
        const auto& body = cases[b];
        const std::string where = group + "/" + body.name;
        std::vector<hsize_t> dims;
        const auto v =
            read_dataset<double>(file.get(), where + "/vertices", H5T_NATIVE_DOUBLE, dims);
        ASSERT_EQ(dims, (std::vector<hsize_t>{body.ref.vertices.size(), 3})) << where;
        for (std::size_t i = 0; i < body.ref.vertices.size(); ++i)
        {
            const Vec3 x = body.ref.vertices[i];
            const Vec3 want = body.spins ? rotor_vertex(x, t) : x;
            for (std::size_t c = 0; c < 3; ++c)
            {
                EXPECT_NEAR(v[3 * i + c], want[static_cast<int>(c)], kTol)
                    << where << " vertex " << i << " component " << c;
            }
        }
        const double angle = body.spins ? kOmega * t : 0.0;
        const double rate = body.spins ? kOmega : 0.0;
        ASSERT_EQ(read_attribute(file.get(), where, "angle").size(), 1u);
        EXPECT_NEAR(read_attribute(file.get(), where, "angle")[0], angle, kTol) << where;
        EXPECT_NEAR(read_attribute(file.get(), where, "angular_velocity")[0], rate, kTol) << where;
        expect_vec3(read_attribute(file.get(), where, "force"), loads[b].force, where + " force");
        expect_vec3(read_attribute(file.get(), where, "torque"), loads[b].torque,
                    where + " torque");
        // The pose attributes reproduce the vertices: x = R x_ref + t with R row-major.
        const auto r = read_attribute(file.get(), where, "rotation");
        const auto tr = read_attribute(file.get(), where, "translation");
        ASSERT_EQ(r.size(), 9u);
        ASSERT_EQ(tr.size(), 3u);
        const Vec3 x0 = body.ref.vertices[0];
        for (std::size_t i = 0; i < 3; ++i)
        {
            const double mapped =
                r[3 * i] * x0.x() + r[3 * i + 1] * x0.y() + r[3 * i + 2] * x0.z() + tr[i];
            EXPECT_NEAR(mapped, v[i], kTol) << where << " pose row " << i;
        }
    }
    expect_faces(file.get(), kRotor, tetrahedron());
    expect_faces(file.get(), kPlate, square());
    EXPECT_EQ(read_string_attribute(file.get(), std::string("/mesh/") + kPlate, "name"),
              "fixed plate");
}

/// Writes steps 0, 100 and 250 (t = 0, 0.1, 0.25 s).
void write_three_steps(mesh::BodySystem& bodies, BodyWriter& writer)
{
    for (const auto& [step, t] : {std::pair<std::int64_t, double>{0, 0.0}, {100, 0.1}, {250, 0.25}})
    {
        advance_to(bodies, t);
        writer.write(step, t, bodies);
    }
}

// ---------------------------------------------------------------------------------------------

TEST(BodyWriter, WritesFacesOnceAndWorldVerticesPerStep)
{
    const SharedTempDir dir("bodies_three_steps");
    ASSERT_FALSE(dir.path().empty());
    mesh::BodySystem bodies = two_bodies();
    BodyWriter writer(MPI_COMM_WORLD, dir.path(), bodies);
    ASSERT_EQ(writer.group_names(), (std::vector<std::string>{kRotor, kPlate}));
    write_three_steps(bodies, writer);
    if (world_rank() != 0)
    {
        return;
    }
    const auto h5 = dir.path() / "bodies.h5";
    expect_step(h5, 0, 0.0);
    expect_step(h5, 100, 0.1);
    expect_step(h5, 250, 0.25);

    const auto xdmf = dir.path() / "bodies.xdmf";
    ASSERT_TRUE(std::filesystem::exists(xdmf));
    EXPECT_FALSE(std::filesystem::exists(dir.path() / "bodies.xdmf.tmp"));
    const std::string xml = read_text(xdmf);
    EXPECT_EQ(count_of(xml, "CollectionType=\"Temporal\""), 1u);
    EXPECT_EQ(count_of(xml, "CollectionType=\"Spatial\""), 3u);
    EXPECT_EQ(count_of(xml, "<Time "), 3u);
    EXPECT_EQ(count_of(xml, "<Grid "), 1u + 3u + 3u * 2u); // temporal, 3 steps, 2 bodies each
    EXPECT_EQ(count_of(xml, "<Grid "), count_of(xml, "</Grid>"));
    EXPECT_EQ(count_of(xml, "TopologyType=\"Triangle\""), 6u);
    EXPECT_EQ(count_of(xml, "bodies.h5:/mesh/rotor/faces"), 3u);
    EXPECT_EQ(count_of(xml, "bodies.h5:/mesh/fixed_plate/faces"), 3u);
    EXPECT_NE(xml.find("bodies.h5:/step_0000000250/rotor/vertices"), std::string::npos);
    EXPECT_NE(xml.find("bodies.h5:/step_0000000100/fixed_plate/vertices"), std::string::npos);
    EXPECT_NE(xml.find("<Time Value=\"0.25\"/>"), std::string::npos);
    EXPECT_NE(xml.find("NumberOfElements=\"4\""), std::string::npos); // tetrahedron faces
    EXPECT_NE(xml.find("NumberOfElements=\"2\""), std::string::npos); // square faces
}

TEST(BodyWriter, WritingAStepAgainReplacesIt)
{
    const SharedTempDir dir("bodies_rewrite");
    ASSERT_FALSE(dir.path().empty());
    mesh::BodySystem bodies = two_bodies();
    BodyWriter writer(MPI_COMM_WORLD, dir.path(), bodies);
    write_three_steps(bodies, writer);
    advance_to(bodies, 0.4);
    writer.write(250, 0.4, bodies); // same step, later time and pose
    if (world_rank() != 0)
    {
        return;
    }
    expect_step(dir.path() / "bodies.h5", 250, 0.4);
    expect_step(dir.path() / "bodies.h5", 100, 0.1);
    const std::string xml = read_text(dir.path() / "bodies.xdmf");
    EXPECT_EQ(count_of(xml, "<Time "), 3u);
    EXPECT_NE(xml.find("<Time Value=\"0.4\"/>"), std::string::npos);
    EXPECT_EQ(xml.find("<Time Value=\"0.25\"/>"), std::string::npos);
}

TEST(BodyWriter, UnwritableFolderThrowsWithPathOnEveryRank)
{
    const SharedTempDir dir("bodies_unwritable");
    ASSERT_FALSE(dir.path().empty());
    // A regular file where the folder should be: not writable even for root.
    const auto not_a_dir = dir.path() / "plain_file";
    if (world_rank() == 0)
    {
        std::ofstream(not_a_dir) << "x";
    }
    MPI_Barrier(MPI_COMM_WORLD);
    const mesh::BodySystem bodies = two_bodies();
    for (const auto& folder : {not_a_dir, dir.path() / "no_such_folder"})
    {
        BodyWriter writer(MPI_COMM_WORLD, folder, bodies);
        try
        {
            writer.write(0, 0.0, bodies);
            ADD_FAILURE() << "expected std::runtime_error for " << folder;
        }
        catch (const std::runtime_error& e)
        {
            EXPECT_NE(std::string(e.what()).find(folder.string()), std::string::npos) << e.what();
        }
    }
}

TEST(BodyWriter, OtherBodiesThanAtConstructionThrow)
{
    const SharedTempDir dir("bodies_mismatch");
    ASSERT_FALSE(dir.path().empty());
    const mesh::BodySystem bodies = two_bodies();
    BodyWriter writer(MPI_COMM_WORLD, dir.path(), bodies);
    mesh::BodySpec lone;
    lone.name = "lone";
    lone.mesh = square();
    const mesh::BodySystem other({lone}, Vec3::Zero());
    EXPECT_THROW(writer.write(0, 0.0, other), std::runtime_error);
    EXPECT_THROW(writer.write(-1, 0.0, bodies), std::runtime_error);
}

TEST(BodyWriter, NoBodiesWritesNoFile)
{
    const SharedTempDir dir("bodies_none");
    ASSERT_FALSE(dir.path().empty());
    const mesh::BodySystem none;
    BodyWriter writer(MPI_COMM_WORLD, dir.path(), none);
    writer.write(0, 0.0, none);
    if (world_rank() == 0)
    {
        EXPECT_FALSE(std::filesystem::exists(dir.path() / "bodies.h5"));
        EXPECT_FALSE(std::filesystem::exists(dir.path() / "bodies.xdmf"));
    }
}

TEST(BodyWriter, DuplicateAndOddNamesGetDistinctGroups)
{
    mesh::BodySpec a;
    a.name = "hammer/1";
    a.mesh = square();
    mesh::BodySpec b = a;
    b.name = "hammer:1";
    mesh::BodySpec c = a;
    c.name = "";
    const mesh::BodySystem bodies({a, b, c}, Vec3::Zero());
    const BodyWriter writer(MPI_COMM_WORLD, "unused", bodies);
    EXPECT_EQ(writer.group_names(), (std::vector<std::string>{"hammer_1", "hammer_1_1", "body"}));
}

/// The Python reader, an XML parse of the index and, where python3-paraview is installed,
/// ParaView's Xdmf3 reader (skipped without /usr/bin/python3 + h5py).
TEST(BodyWriter, PythonReaderAndXmlParserAgree)
{
    const SharedTempDir dir("bodies_python");
    ASSERT_FALSE(dir.path().empty());
    mesh::BodySystem bodies = two_bodies();
    BodyWriter writer(MPI_COMM_WORLD, dir.path(), bodies);
    write_three_steps(bodies, writer);
    if (world_rank() != 0)
    {
        return;
    }
    if (std::system("/usr/bin/python3 -c 'import h5py' >/dev/null 2>&1") != 0)
    {
        GTEST_SKIP() << "/usr/bin/python3 with h5py not available";
    }
    // Independent of the C++ side: the rotor's first vertex after 0.25 s about z through
    // (0.1, 0.2): r = (0.05, 0), so x = 0.1 + 0.05 cos(0.75), y = 0.2 + 0.05 sin(0.75).
    const std::string script =
        "import sys, math, xml.etree.ElementTree as ET\n"
        "sys.path.insert(0, sys.argv[1] + '/postproc')\n"
        "from stalkdem_h5 import read_bodies\n"
        "root = ET.parse(sys.argv[2] + '/bodies.xdmf').getroot()\n"
        "assert root.tag == 'Xdmf', root.tag\n"
        "assert len(root.findall('.//Grid')) == 10\n"
        "steps = read_bodies(sys.argv[2])\n"
        "assert [s['step'] for s in steps] == [0, 100, 250]\n"
        "assert [s['time'] for s in steps] == [0.0, 0.1, 0.25]\n"
        "rotor = steps[2]['bodies']['rotor']\n"
        "assert rotor['vertices'].shape == (4, 3) and rotor['faces'].shape == (4, 3)\n"
        "x, y = rotor['vertices'][0][:2]\n"
        "assert abs(x - (0.1 + 0.05 * math.cos(0.75))) < 1e-12, x\n"
        "assert abs(y - (0.2 + 0.05 * math.sin(0.75))) < 1e-12, y\n"
        "assert abs(rotor['angle'] - 0.75) < 1e-12\n"
        "assert steps[0]['bodies']['fixed_plate']['name'] == 'fixed plate'\n"
        // ParaView 5.11's own Xdmf3 reader (python3-paraview), when installed: it must see
        // three times and, at the last, two triangle grids with the rotor turned. The path is
        // absolute: Xdmf3 resolves the HDF5 name wrongly for a bare relative file name.
        "try:\n"
        "    from vtkmodules.vtkIOXdmf3 import vtkXdmf3Reader\n"
        "    from vtkmodules.vtkCommonExecutionModel import vtkStreamingDemandDrivenPipeline\n"
        "except ImportError:\n"
        "    sys.exit(0)\n"
        "import os\n"
        "r = vtkXdmf3Reader()\n"
        "r.SetFileName(os.path.abspath(sys.argv[2] + '/bodies.xdmf'))\n"
        "r.UpdateInformation()\n"
        "times = r.GetOutputInformation(0).Get(vtkStreamingDemandDrivenPipeline.TIME_STEPS())\n"
        "assert list(times) == [0.0, 0.1, 0.25], times\n"
        "r.UpdateTimeStep(0.25)\n"
        "out = r.GetOutputDataObject(0)\n"
        "assert out.GetNumberOfBlocks() == 2\n"
        "grid = out.GetBlock(0)\n"
        "assert (grid.GetNumberOfPoints(), grid.GetNumberOfCells()) == (4, 4)\n"
        "assert grid.GetCellType(0) == 5  # VTK_TRIANGLE\n"
        "px, py = grid.GetPoint(0)[:2]\n"
        "assert abs(px - (0.1 + 0.05 * math.cos(0.75))) < 1e-12, px\n"
        "assert abs(py - (0.2 + 0.05 * math.sin(0.75))) < 1e-12, py\n"
        "assert out.GetBlock(1).GetNumberOfCells() == 2\n";
    const auto script_path = dir.path() / "check.py";
    std::ofstream(script_path) << script;
    const std::string command = "/usr/bin/python3 " + script_path.string() + " " +
                                STALKDEM_SOURCE_DIR + " " + dir.path().string();
    EXPECT_EQ(std::system(command.c_str()), 0) << command;
}

// ---------------------------------------------------------------------------------------------
// resume(): a restarted run continues the file of the run it restarts from

/// Names of the root group's links, in name order (rank 0, after the writer closed the file).
std::vector<std::string> root_groups(const std::filesystem::path& h5)
{
    stalkdem::h5::File file{H5Fopen(h5.c_str(), H5F_ACC_RDONLY, H5P_DEFAULT)};
    EXPECT_TRUE(file.valid()) << h5;
    H5G_info_t info{};
    if (!file || H5Gget_info(file.get(), &info) < 0)
    {
        return {};
    }
    std::vector<std::string> names;
    for (hsize_t i = 0; i < info.nlinks; ++i)
    {
        std::array<char, 64> buffer{};
        H5Lget_name_by_idx(file.get(), ".", H5_INDEX_NAME, H5_ITER_INC, i, buffer.data(),
                           buffer.size(), H5P_DEFAULT);
        names.emplace_back(buffer.data());
    }
    return names;
}

/// The XDMF times must all be there, in this order, and nothing else.
void expect_xdmf_times(const std::string& xml, const std::vector<std::string>& times)
{
    EXPECT_EQ(count_of(xml, "<Time "), times.size()) << xml;
    std::size_t last = 0;
    for (const std::string& t : times)
    {
        const auto at = xml.find("<Time Value=\"" + t + "\"/>");
        ASSERT_NE(at, std::string::npos) << "time " << t;
        EXPECT_GT(at, last) << "time " << t << " out of order";
        last = at;
    }
}

TEST(BodyWriter, ResumeDropsLaterStepsAndContinuesTheFile)
{
    const SharedTempDir dir("bodies_resume");
    ASSERT_FALSE(dir.path().empty());
    mesh::BodySystem bodies = two_bodies();
    {
        BodyWriter killed_run(MPI_COMM_WORLD, dir.path(), bodies);
        for (const auto& [step, t] :
             {std::pair<std::int64_t, double>{0, 0.0}, {100, 0.1}, {200, 0.2}, {300, 0.3}})
        {
            advance_to(bodies, t);
            killed_run.write(step, t, bodies);
        }
    }
    BodyWriter writer(MPI_COMM_WORLD, dir.path(), bodies);
    writer.resume(150);
    // Step 200 again at another time (so another pose and load), then a step never written.
    for (const auto& [step, t] : {std::pair<std::int64_t, double>{200, 0.25}, {400, 0.4}})
    {
        advance_to(bodies, t);
        writer.write(step, t, bodies);
    }
    if (world_rank() != 0)
    {
        return;
    }
    const auto h5 = dir.path() / "bodies.h5";
    EXPECT_EQ(root_groups(h5),
              (std::vector<std::string>{"mesh", "step_0000000000", "step_0000000100",
                                        "step_0000000200", "step_0000000400"}));
    expect_step(h5, 0, 0.0);
    expect_step(h5, 100, 0.1);
    expect_step(h5, 200, 0.25);
    expect_step(h5, 400, 0.4);
    const std::string xml = read_text(dir.path() / "bodies.xdmf");
    expect_xdmf_times(xml, {"0", "0.1", "0.25", "0.4"});
    EXPECT_EQ(count_of(xml, "<Grid "), 1u + 4u + 4u * 2u); // temporal, 4 steps, 2 bodies each
    EXPECT_NE(xml.find("bodies.h5:/step_0000000100/rotor/vertices"), std::string::npos);
    EXPECT_EQ(xml.find("step_0000000300"), std::string::npos);
}

TEST(BodyWriter, ResumeWithoutAFileDoesNothing)
{
    const SharedTempDir dir("bodies_resume_none");
    ASSERT_FALSE(dir.path().empty());
    mesh::BodySystem bodies = two_bodies();
    BodyWriter writer(MPI_COMM_WORLD, dir.path(), bodies);
    writer.resume(150);
    if (world_rank() == 0) // resume() ends with a broadcast from rank 0: it is done here
    {
        EXPECT_FALSE(std::filesystem::exists(dir.path() / "bodies.h5"));
        EXPECT_FALSE(std::filesystem::exists(dir.path() / "bodies.xdmf"));
    }
    advance_to(bodies, 0.2);
    writer.write(200, 0.2, bodies);
    if (world_rank() != 0)
    {
        return;
    }
    EXPECT_EQ(root_groups(dir.path() / "bodies.h5"),
              (std::vector<std::string>{"mesh", "step_0000000200"}));
    expect_step(dir.path() / "bodies.h5", 200, 0.2); // /mesh was written: the file is complete
    expect_xdmf_times(read_text(dir.path() / "bodies.xdmf"), {"0.2"});
}

/// resume() must throw on every rank, naming the file, and write no index.
void expect_resume_refused(const std::filesystem::path& dir)
{
    const mesh::BodySystem bodies = two_bodies();
    BodyWriter writer(MPI_COMM_WORLD, dir, bodies);
    try
    {
        writer.resume(150);
        ADD_FAILURE() << "expected std::runtime_error";
    }
    catch (const std::runtime_error& e)
    {
        EXPECT_NE(std::string(e.what()).find(writer.h5_path().string()), std::string::npos)
            << e.what();
    }
    EXPECT_FALSE(std::filesystem::exists(dir / "bodies.xdmf.tmp"));
}

TEST(BodyWriter, ResumeOnANonHdf5FileThrowsWithPath)
{
    const SharedTempDir dir("bodies_resume_text");
    ASSERT_FALSE(dir.path().empty());
    if (world_rank() == 0)
    {
        std::ofstream(dir.path() / "bodies.h5") << "not an HDF5 file\n";
    }
    MPI_Barrier(MPI_COMM_WORLD);
    expect_resume_refused(dir.path());
    if (world_rank() == 0)
    {
        EXPECT_EQ(read_text(dir.path() / "bodies.h5"), "not an HDF5 file\n");
        EXPECT_FALSE(std::filesystem::exists(dir.path() / "bodies.xdmf"));
    }
}

TEST(BodyWriter, ResumeOnAFileOfOtherBodiesThrowsAndDeletesNothing)
{
    const SharedTempDir dir("bodies_resume_other");
    ASSERT_FALSE(dir.path().empty());
    mesh::BodySpec lone;
    lone.name = "lone";
    lone.mesh = square();
    const mesh::BodySystem other({lone}, Vec3::Zero());
    {
        // An earlier run of another deck: one body, and a step that resume(150) would delete.
        BodyWriter earlier(MPI_COMM_WORLD, dir.path(), other);
        earlier.write(0, 0.0, other);
        earlier.write(900, 0.9, other);
    }
    const std::string xml_before = read_text(dir.path() / "bodies.xdmf");
    expect_resume_refused(dir.path());
    if (world_rank() == 0)
    {
        EXPECT_EQ(root_groups(dir.path() / "bodies.h5"),
                  (std::vector<std::string>{"mesh", "step_0000000000", "step_0000000900"}));
        EXPECT_EQ(read_text(dir.path() / "bodies.xdmf"), xml_before);
    }
}

} // namespace
