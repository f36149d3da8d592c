/// \file
/// SnapshotWriter: what lands in snapshots.h5 (read back with the HDF5 C API) and in the XDMF
/// index. Run it on any number of ranks (mpiexec -n 1, 2, ...): particles are split into
/// contiguous blocks by rank so that offsets, ghosts and bonds across ranks are exercised, and
/// (ScatteredModel) dealt out to the ranks interleaved and stored in shuffled order, so that the
/// gid-sorted row order is exercised. Set STALKDEM_KEEP_TEST_OUTPUT=1 to keep the files (the
/// folder is printed); set STALKDEM_SNAPSHOT_OUT=DIR to have ScatteredModelIntoFolder write its
/// file there (tests/parallel/snapshot_ranks.sh reads it back on other rank counts).

#include "io/h5_handles.hpp"
#include "io/snapshot_writer.hpp"

#include <gtest/gtest.h>
#include <hdf5.h>
#include <mpi.h>

#include <algorithm>
#include <array>
#include <cstdint>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <functional>
#include <iostream>
#include <iterator>
#include <map>
#include <memory>
#include <sstream>
#include <string>
#include <utility>
#include <vector>

namespace
{

using stalkdem::BondBreakMode;
using stalkdem::BondStore;
using stalkdem::GlobalId;
using stalkdem::ParticleStore;
using stalkdem::SnapshotWriter;
using stalkdem::Vec3;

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

int world_size()
{
    int size = 1;
    MPI_Comm_size(MPI_COMM_WORLD, &size);
    return size;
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
// The global model: a chain of kParticles particles, bonds between neighbours, one broken.

constexpr int kParticles = 5;

GlobalId gid_of(int i)
{
    return 1000 + 7 * static_cast<GlobalId>(i);
}

Vec3 position_of(int i, double shift)
{
    return {0.01 * i + shift, -0.02 * i, 0.5 + i};
}

struct GlobalBond
{
    int a, b;
    BondBreakMode state;
};

std::vector<GlobalBond> chain_bonds()
{
    return {{0, 1, BondBreakMode::kIntact},
            {1, 2, BondBreakMode::kTensile},
            {2, 3, BondBreakMode::kIntact},
            {3, 4, BondBreakMode::kIntact}};
}

using OwnerFn = std::function<int(int)>;

/// Contiguous blocks in rank order, so particle i lands in global row i.
int block_owner(int i)
{
    return i * world_size() / kParticles;
}

void push_particle(ParticleStore& p, int i, double shift)
{
    p.gid.push_back(gid_of(i));
    p.material.push_back(i % 3);
    p.group.push_back(-1);
    p.radius.push_back(0.001 * (i + 1));
    p.mass.push_back(1e-5 * (i + 1));
    p.motion.push_back(static_cast<std::uint8_t>(i % 4 == 0 ? stalkdem::kHeld : stalkdem::kFree));
    p.position.push_back(position_of(i, shift));
    p.velocity.push_back(Vec3(0.1 * i, 0.2 * i, 0.3 * i));
    p.angular_velocity.push_back(Vec3(i, 0.0, -i));
    p.force.push_back(Vec3(0.0, 0.0, -9.81 * i));
}

/// This rank's part: owned particles, then ghosts for bond partners owned elsewhere, then an
/// unrelated ghost that must never be written.
ParticleStore local_particles(const OwnerFn& owner, double shift, std::vector<int>& local_of)
{
    ParticleStore p;
    local_of.assign(kParticles, -1);
    const int me = world_rank();
    for (int i = 0; i < kParticles; ++i)
    {
        if (owner(i) == me)
        {
            local_of[static_cast<std::size_t>(i)] = static_cast<int>(p.size());
            push_particle(p, i, shift);
        }
    }
    p.n_owned = p.size();
    for (const GlobalBond& gb : chain_bonds())
    {
        for (const int i : {gb.a, gb.b})
        {
            const bool touches_me = owner(gb.a) == me || owner(gb.b) == me;
            if (touches_me && local_of[static_cast<std::size_t>(i)] < 0)
            {
                local_of[static_cast<std::size_t>(i)] = static_cast<int>(p.size());
                push_particle(p, i, shift);
            }
        }
    }
    push_particle(p, 0, 100.0);
    p.gid.back() = 999999;
    return p;
}

/// Every bond touching an owned particle, so a bond across ranks is stored on both of them.
BondStore local_bonds(const OwnerFn& owner, const std::vector<int>& local_of,
                      BondBreakMode last_state)
{
    BondStore b;
    const int me = world_rank();
    const auto all = chain_bonds();
    for (std::size_t k = 0; k < all.size(); ++k)
    {
        const GlobalBond& gb = all[k];
        if (owner(gb.a) != me && owner(gb.b) != me)
        {
            continue;
        }
        const double kd = static_cast<double>(k);
        b.gid_a.push_back(gid_of(gb.a));
        b.gid_b.push_back(gid_of(gb.b));
        b.a.push_back(static_cast<std::size_t>(local_of[static_cast<std::size_t>(gb.a)]));
        b.b.push_back(static_cast<std::size_t>(local_of[static_cast<std::size_t>(gb.b)]));
        b.normal_force.push_back(Vec3(kd, 0.0, 1.0));
        b.shear_force.push_back(Vec3(0.0, kd, 0.0));
        b.sigma_max.push_back(1.0e6 * (kd + 1.0));
        b.tau_max.push_back(2.0e5 * (kd + 1.0));
        b.state.push_back(k + 1 == all.size() ? last_state : gb.state);
    }
    return b;
}

// ---------------------------------------------------------------------------------------------
// Reading back with the plain HDF5 C API (rank 0, serial driver, after the writer closed it)

template <class T>
std::vector<T> read_dataset(hid_t file, const std::string& name, hid_t mem_type,
                            std::vector<hsize_t>& dims)
{
    stalkdem::h5::Dataset dset{H5Dopen2(file, name.c_str(), H5P_DEFAULT)};
    if (!dset)
    {
        ADD_FAILURE() << "missing dataset " << name;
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

template <class T> T read_attribute(hid_t obj, const char* name, hid_t mem_type)
{
    T value{};
    stalkdem::h5::Attribute attr{H5Aopen(obj, name, H5P_DEFAULT)};
    EXPECT_TRUE(attr.valid()) << name;
    if (attr)
    {
        EXPECT_GE(H5Aread(attr.get(), mem_type, &value), 0) << name;
    }
    return value;
}

std::string read_units(hid_t file, const std::string& dataset)
{
    stalkdem::h5::Dataset dset{H5Dopen2(file, dataset.c_str(), H5P_DEFAULT)};
    stalkdem::h5::Attribute attr{H5Aopen(dset.get(), "units", H5P_DEFAULT)};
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

/// Expected content of one chain snapshot.
struct Expected
{
    std::string group;
    double time;
    std::int64_t step;
    double shift;
    std::vector<int> bonds; ///< indices into chain_bonds() that must be written, in order
};

void expect_particles(hid_t file, const Expected& e)
{
    std::vector<hsize_t> dims;
    const auto ids = read_dataset<std::uint64_t>(file, e.group + "/id", H5T_NATIVE_UINT64, dims);
    ASSERT_EQ(dims, (std::vector<hsize_t>{kParticles}));
    const auto pos = read_dataset<double>(file, e.group + "/position", H5T_NATIVE_DOUBLE, dims);
    ASSERT_EQ(dims, (std::vector<hsize_t>{kParticles, 3}));
    const auto mat =
        read_dataset<std::int32_t>(file, e.group + "/material", H5T_NATIVE_INT32, dims);
    const auto rad = read_dataset<double>(file, e.group + "/radius", H5T_NATIVE_DOUBLE, dims);
    const auto mass = read_dataset<double>(file, e.group + "/mass", H5T_NATIVE_DOUBLE, dims);
    const auto motion =
        read_dataset<std::uint8_t>(file, e.group + "/motion", H5T_NATIVE_UINT8, dims);
    const auto frc = read_dataset<double>(file, e.group + "/force", H5T_NATIVE_DOUBLE, dims);
    ASSERT_EQ(dims, (std::vector<hsize_t>{kParticles, 3}));
    const auto vtx =
        read_dataset<std::int64_t>(file, e.group + "/vertex_index", H5T_NATIVE_INT64, dims);
    for (int i = 0; i < kParticles; ++i)
    {
        const auto u = static_cast<std::size_t>(i);
        EXPECT_EQ(ids[u], gid_of(i));
        EXPECT_EQ(mat[u], i % 3);
        EXPECT_DOUBLE_EQ(rad[u], 0.001 * (i + 1));
        EXPECT_DOUBLE_EQ(mass[u], 1e-5 * (i + 1));
        EXPECT_EQ(motion[u], i % 4 == 0 ? stalkdem::kHeld : stalkdem::kFree);
        EXPECT_EQ(vtx[u], i);
        EXPECT_DOUBLE_EQ(frc[3 * u + 2], -9.81 * i);
        for (int c = 0; c < 3; ++c)
        {
            EXPECT_DOUBLE_EQ(pos[3 * u + static_cast<std::size_t>(c)], position_of(i, e.shift)[c])
                << "particle " << i << " component " << c;
        }
    }
    EXPECT_EQ(read_units(file, e.group + "/position"), "m");
    EXPECT_EQ(read_units(file, e.group + "/velocity"), "m/s");
}

void expect_bonds(hid_t file, const Expected& e)
{
    const auto m = static_cast<hsize_t>(e.bonds.size());
    std::vector<hsize_t> dims;
    const auto ids =
        read_dataset<std::uint64_t>(file, e.group + "/bond_ids", H5T_NATIVE_UINT64, dims);
    ASSERT_EQ(dims, (std::vector<hsize_t>{m, 2}));
    const auto conn =
        read_dataset<std::int64_t>(file, e.group + "/bond_connectivity", H5T_NATIVE_INT64, dims);
    ASSERT_EQ(dims, (std::vector<hsize_t>{m, 2}));
    const auto sigma =
        read_dataset<double>(file, e.group + "/bond_sigma_max", H5T_NATIVE_DOUBLE, dims);
    ASSERT_EQ(dims, (std::vector<hsize_t>{m}));
    const auto normal =
        read_dataset<double>(file, e.group + "/bond_normal_force", H5T_NATIVE_DOUBLE, dims);
    ASSERT_EQ(dims, (std::vector<hsize_t>{m, 3}));
    const auto all = chain_bonds();
    for (std::size_t j = 0; j < e.bonds.size(); ++j)
    {
        const auto k = static_cast<std::size_t>(e.bonds[j]);
        EXPECT_EQ(ids[2 * j], gid_of(all[k].a));
        EXPECT_EQ(ids[2 * j + 1], gid_of(all[k].b));
        EXPECT_EQ(conn[2 * j], all[k].a) << "row of particle a, bond " << j;
        EXPECT_EQ(conn[2 * j + 1], all[k].b) << "row of particle b, bond " << j;
        EXPECT_DOUBLE_EQ(sigma[j], 1.0e6 * (static_cast<double>(k) + 1.0));
        EXPECT_DOUBLE_EQ(normal[3 * j], static_cast<double>(k));
    }
    EXPECT_EQ(read_units(file, e.group + "/bond_sigma_max"), "Pa");
}

void expect_snapshot(const std::filesystem::path& h5, const Expected& e)
{
    stalkdem::h5::File file{H5Fopen(h5.c_str(), H5F_ACC_RDONLY, H5P_DEFAULT)};
    ASSERT_TRUE(file.valid()) << h5;
    stalkdem::h5::Group group{H5Gopen2(file.get(), e.group.c_str(), H5P_DEFAULT)};
    ASSERT_TRUE(group.valid()) << e.group;
    EXPECT_DOUBLE_EQ(read_attribute<double>(group.get(), "time", H5T_NATIVE_DOUBLE), e.time);
    EXPECT_EQ(read_attribute<std::int64_t>(group.get(), "step", H5T_NATIVE_INT64), e.step);
    expect_particles(file.get(), e);
    expect_bonds(file.get(), e);
}

/// Writes the chain at step 10 and, with its last bond broken, at step 20; checks both.
void check_chain(const OwnerFn& owner, const std::string& tag)
{
    const SharedTempDir dir(tag);
    ASSERT_FALSE(dir.path().empty());
    SnapshotWriter writer(MPI_COMM_WORLD, dir.path());
    std::vector<int> local_of;
    {
        const ParticleStore p = local_particles(owner, 0.0, local_of);
        const BondStore b = local_bonds(owner, local_of, BondBreakMode::kIntact);
        writer.write(10, 1.0e-3, p, b);
    }
    {
        const ParticleStore p = local_particles(owner, 1.0e-3, local_of);
        const BondStore b = local_bonds(owner, local_of, BondBreakMode::kShear);
        writer.write(20, 2.0e-3, p, b);
    }
    if (world_rank() != 0)
    {
        return;
    }
    const auto h5 = dir.path() / "snapshots.h5";
    expect_snapshot(h5, {"/step_0000000010", 1.0e-3, 10, 0.0, {0, 2, 3}});
    expect_snapshot(h5, {"/step_0000000020", 2.0e-3, 20, 1.0e-3, {0, 2}});

    const auto xdmf = dir.path() / "snapshots.xdmf";
    ASSERT_TRUE(std::filesystem::exists(xdmf));
    EXPECT_FALSE(std::filesystem::exists(dir.path() / "snapshots.xdmf.tmp"));
    const std::string xml = read_text(xdmf);
    EXPECT_EQ(count_of(xml, "CollectionType=\"Temporal\""), 1u);
    EXPECT_EQ(count_of(xml, "<Time "), 2u);
    EXPECT_EQ(count_of(xml, "<Grid "), count_of(xml, "</Grid>"));
    EXPECT_EQ(count_of(xml, "<Grid Name=\"particles\""), 2u);
    EXPECT_EQ(count_of(xml, "<Grid Name=\"bonds\""), 2u);
    EXPECT_NE(xml.find("snapshots.h5:/step_0000000010/position"), std::string::npos);
    EXPECT_NE(xml.find("snapshots.h5:/step_0000000020/bond_connectivity"), std::string::npos);
    EXPECT_NE(xml.find("Dimensions=\"3 2\""), std::string::npos);
    EXPECT_NE(xml.find("Dimensions=\"2 2\""), std::string::npos);
    EXPECT_NE(xml.find("NumberType=\"UInt\" Precision=\"8\""), std::string::npos);
}

TEST(SnapshotWriter, WritesOwnedParticlesAndIntactBondsOverTwoSteps)
{
    check_chain(block_owner, "snapshot_chain");
}

TEST(SnapshotWriter, RanksWithoutParticlesWriteEmptySlices)
{
    const int last = world_size() - 1;
    check_chain([last](int) { return last; }, "snapshot_one_rank");
}

TEST(SnapshotWriter, WritingAStepAgainReplacesIt)
{
    const SharedTempDir dir("snapshot_rewrite");
    ASSERT_FALSE(dir.path().empty());
    SnapshotWriter writer(MPI_COMM_WORLD, dir.path());
    std::vector<int> local_of;
    for (const double shift : {0.0, 5.0e-3})
    {
        const ParticleStore p = local_particles(block_owner, shift, local_of);
        writer.write(7, 0.5, p, local_bonds(block_owner, local_of, BondBreakMode::kShear));
    }
    if (world_rank() != 0)
    {
        return;
    }
    expect_snapshot(dir.path() / "snapshots.h5", {"/step_0000000007", 0.5, 7, 5.0e-3, {0, 2}});
    EXPECT_EQ(count_of(read_text(dir.path() / "snapshots.xdmf"), "<Time "), 1u);
}

TEST(SnapshotWriter, EmptyStoreGivesValidEmptyDatasets)
{
    const SharedTempDir dir("snapshot_empty");
    ASSERT_FALSE(dir.path().empty());
    SnapshotWriter writer(MPI_COMM_WORLD, dir.path());
    writer.write(0, 0.0, ParticleStore{}, BondStore{});
    if (world_rank() != 0)
    {
        return;
    }
    stalkdem::h5::File file{
        H5Fopen((dir.path() / "snapshots.h5").c_str(), H5F_ACC_RDONLY, H5P_DEFAULT)};
    ASSERT_TRUE(file.valid());
    std::vector<hsize_t> dims;
    EXPECT_TRUE(
        read_dataset<std::uint64_t>(file.get(), "/step_0000000000/id", H5T_NATIVE_UINT64, dims)
            .empty());
    EXPECT_EQ(dims, (std::vector<hsize_t>{0}));
    read_dataset<double>(file.get(), "/step_0000000000/position", H5T_NATIVE_DOUBLE, dims);
    EXPECT_EQ(dims, (std::vector<hsize_t>{0, 3}));
    read_dataset<std::int64_t>(file.get(), "/step_0000000000/bond_connectivity", H5T_NATIVE_INT64,
                               dims);
    EXPECT_EQ(dims, (std::vector<hsize_t>{0, 2}));
    read_dataset<double>(file.get(), "/step_0000000000/bond_tau_max", H5T_NATIVE_DOUBLE, dims);
    EXPECT_EQ(dims, (std::vector<hsize_t>{0}));

    const std::string xml = read_text(dir.path() / "snapshots.xdmf");
    EXPECT_EQ(count_of(xml, "<Time "), 1u);
    EXPECT_EQ(count_of(xml, "Name=\"particles\""), 0u); // no zero-sized DataItems
}

TEST(SnapshotWriter, MissingFolderThrowsWithPath)
{
    const SharedTempDir dir("snapshot_missing");
    ASSERT_FALSE(dir.path().empty());
    const auto missing = dir.path() / "no_such_folder";
    SnapshotWriter writer(MPI_COMM_WORLD, missing);
    try
    {
        writer.write(0, 0.0, ParticleStore{}, BondStore{});
        ADD_FAILURE() << "expected std::runtime_error";
    }
    catch (const std::runtime_error& e)
    {
        EXPECT_NE(std::string(e.what()).find(missing.string()), std::string::npos) << e.what();
    }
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

/// Chain snapshot at \p step, time step * 1e-5 s, with the last bond intact or broken.
void write_chain(SnapshotWriter& writer, std::int64_t step, double shift, BondBreakMode last)
{
    std::vector<int> local_of;
    const ParticleStore p = local_particles(block_owner, shift, local_of);
    writer.write(step, 1.0e-5 * static_cast<double>(step), p,
                 local_bonds(block_owner, local_of, last));
}

/// Positions of the XDMF times, which must all be there, in this order, and nothing else.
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

TEST(SnapshotWriter, ResumeDropsLaterStepsAndContinuesTheFile)
{
    const SharedTempDir dir("snapshot_resume");
    ASSERT_FALSE(dir.path().empty());
    {
        SnapshotWriter killed_run(MPI_COMM_WORLD, dir.path());
        for (const std::int64_t step : {0, 100, 200, 300})
        {
            write_chain(killed_run, step, 0.0, BondBreakMode::kIntact);
        }
    }
    SnapshotWriter writer(MPI_COMM_WORLD, dir.path());
    writer.resume(150);
    // Step 200 again, now moved and with its last bond broken; then a step never written.
    write_chain(writer, 200, 2.0e-3, BondBreakMode::kShear);
    write_chain(writer, 400, 4.0e-3, BondBreakMode::kShear);
    if (world_rank() != 0)
    {
        return;
    }
    const auto h5 = dir.path() / "snapshots.h5";
    EXPECT_EQ(root_groups(h5), (std::vector<std::string>{"step_0000000000", "step_0000000100",
                                                         "step_0000000200", "step_0000000400"}));
    expect_snapshot(h5, {"/step_0000000000", 0.0, 0, 0.0, {0, 2, 3}});
    expect_snapshot(h5, {"/step_0000000100", 1.0e-3, 100, 0.0, {0, 2, 3}});
    expect_snapshot(h5, {"/step_0000000200", 2.0e-3, 200, 2.0e-3, {0, 2}});
    expect_snapshot(h5, {"/step_0000000400", 4.0e-3, 400, 4.0e-3, {0, 2}});
    const std::string xml = read_text(dir.path() / "snapshots.xdmf");
    expect_xdmf_times(xml, {"0", "0.001", "0.002", "0.004"});
    // The kept steps' sizes come back from the file: 3 bonds at 0 and 100, 2 at 200 and 400.
    EXPECT_EQ(count_of(xml, "Dimensions=\"3 2\""), 2u);
    EXPECT_EQ(count_of(xml, "Dimensions=\"2 2\""), 2u);
    // Per step: position (twice: particles and bonds grid), velocity, angular_velocity, force.
    EXPECT_EQ(count_of(xml, "Dimensions=\"5 3\""), 4u * 5u);
}

TEST(SnapshotWriter, ResumeWithoutAFileDoesNothing)
{
    const SharedTempDir dir("snapshot_resume_none");
    ASSERT_FALSE(dir.path().empty());
    SnapshotWriter writer(MPI_COMM_WORLD, dir.path());
    writer.resume(150);
    MPI_Barrier(MPI_COMM_WORLD); // rank 0 looks only after every rank has resumed
    if (world_rank() == 0)
    {
        EXPECT_FALSE(std::filesystem::exists(dir.path() / "snapshots.h5"));
        EXPECT_FALSE(std::filesystem::exists(dir.path() / "snapshots.xdmf"));
    }
    write_chain(writer, 200, 0.0, BondBreakMode::kIntact);
    if (world_rank() != 0)
    {
        return;
    }
    EXPECT_EQ(root_groups(dir.path() / "snapshots.h5"),
              (std::vector<std::string>{"step_0000000200"}));
    expect_xdmf_times(read_text(dir.path() / "snapshots.xdmf"), {"0.002"});
}

/// resume() must throw on every rank, naming the file, and leave it as it was.
void expect_resume_refused(const std::filesystem::path& dir)
{
    SnapshotWriter writer(MPI_COMM_WORLD, dir);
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
    EXPECT_FALSE(std::filesystem::exists(dir / "snapshots.xdmf"));
}

TEST(SnapshotWriter, ResumeOnANonHdf5FileThrowsWithPath)
{
    const SharedTempDir dir("snapshot_resume_text");
    ASSERT_FALSE(dir.path().empty());
    if (world_rank() == 0)
    {
        std::ofstream(dir.path() / "snapshots.h5") << "not an HDF5 file\n";
    }
    MPI_Barrier(MPI_COMM_WORLD);
    expect_resume_refused(dir.path());
    if (world_rank() == 0)
    {
        EXPECT_EQ(read_text(dir.path() / "snapshots.h5"), "not an HDF5 file\n");
    }
}

TEST(SnapshotWriter, ResumeOnAForeignHdf5FileThrowsAndDeletesNothing)
{
    const SharedTempDir dir("snapshot_resume_foreign");
    ASSERT_FALSE(dir.path().empty());
    const auto h5 = dir.path() / "snapshots.h5";
    if (world_rank() == 0)
    {
        // Groups named like ours but without the time and step attributes; the later one would
        // be deleted by resume(150) if the file were accepted.
        stalkdem::h5::File file{H5Fcreate(h5.c_str(), H5F_ACC_TRUNC, H5P_DEFAULT, H5P_DEFAULT)};
        for (const char* name : {"step_0000000005", "step_0000000900"})
        {
            stalkdem::h5::Group{
                H5Gcreate2(file.get(), name, H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT)};
        }
    }
    MPI_Barrier(MPI_COMM_WORLD);
    expect_resume_refused(dir.path());
    if (world_rank() == 0)
    {
        EXPECT_EQ(root_groups(h5),
                  (std::vector<std::string>{"step_0000000005", "step_0000000900"}));
    }
}

// ---------------------------------------------------------------------------------------------
// Scattered model: gids that do not follow the particle index, particles dealt out to the ranks
// interleaved and stored in shuffled order, several bonds per particle a and bonds stored with a
// ghost as particle a. Whatever the rank count, rows must come out sorted by gid and bonds by
// (gid_a, gid_b).

constexpr int kScattered = 13;

/// A permutation of 5000, 5003, ..., 5036 (5 and 13 are coprime), not monotonic in i.
GlobalId scattered_gid(int i)
{
    return 5000 + 3 * static_cast<GlobalId>((i * 5) % kScattered);
}

/// Interleaved over the ranks: neighbours in gid or in index mostly live on different ranks.
int scattered_owner(int i)
{
    return (7 * i + 3) % world_size();
}

/// Particle index pairs; several share particle a. Bond 3 is broken at both steps, bond 10
/// only at the second one.
std::vector<std::pair<int, int>> scattered_pairs()
{
    return {{0, 1}, {0, 2}, {0, 5}, {1, 2},  {3, 4},   {3, 9},   {4, 12}, {5, 6},
            {6, 7}, {7, 8}, {8, 9}, {9, 10}, {10, 11}, {11, 12}, {2, 12}, {1, 7}};
}

bool scattered_intact(std::size_t k, int snapshot)
{
    return k != 3 && !(snapshot == 1 && k == 10);
}

/// This rank's part: owned particles in the shuffled order i = (stride j + 1) mod 13, then
/// ghosts for partners owned elsewhere; every bond touching an owned particle, in reverse order,
/// with a the particle of lower gid (BondStore's convention).
std::pair<ParticleStore, BondStore> scattered_local(const OwnerFn& owner, int stride, double shift,
                                                    int snapshot)
{
    ParticleStore p;
    std::vector<int> local_of(kScattered, -1);
    const int me = world_rank();
    const auto add = [&](int i)
    {
        local_of[static_cast<std::size_t>(i)] = static_cast<int>(p.size());
        push_particle(p, i, shift);
        p.gid.back() = scattered_gid(i);
    };
    for (int j = 0; j < kScattered; ++j)
    {
        const int i = (stride * j + 1) % kScattered;
        if (owner(i) == me)
        {
            add(i);
        }
    }
    p.n_owned = p.size();
    const auto pairs = scattered_pairs();
    BondStore b;
    for (std::size_t k = pairs.size(); k-- > 0;)
    {
        auto [i, j] = pairs[k];
        if (owner(i) != me && owner(j) != me)
        {
            continue;
        }
        if (scattered_gid(i) > scattered_gid(j))
        {
            std::swap(i, j);
        }
        for (const int q : {i, j})
        {
            if (local_of[static_cast<std::size_t>(q)] < 0)
            {
                add(q);
            }
        }
        const double kd = static_cast<double>(k);
        b.gid_a.push_back(scattered_gid(i));
        b.gid_b.push_back(scattered_gid(j));
        b.a.push_back(static_cast<std::size_t>(local_of[static_cast<std::size_t>(i)]));
        b.b.push_back(static_cast<std::size_t>(local_of[static_cast<std::size_t>(j)]));
        b.normal_force.push_back(Vec3(kd, 0.0, 1.0));
        b.shear_force.push_back(Vec3(0.0, kd, 0.0));
        b.sigma_max.push_back(1.0e6 * (kd + 1.0));
        b.tau_max.push_back(2.0e5 * (kd + 1.0));
        b.state.push_back(scattered_intact(k, snapshot) ? BondBreakMode::kIntact
                                                        : BondBreakMode::kTensile);
    }
    return {std::move(p), std::move(b)};
}

/// Expected rows, worked out here from the model alone: particle indices in gid order, and
/// intact bond indices in (gid_a, gid_b) order with their (a, b) particle indices.
struct ScatteredRows
{
    std::vector<int> particles;
    std::vector<std::size_t> bonds;
    std::vector<std::pair<int, int>> ends; ///< (a, b) of each bond row, a of lower gid
};

ScatteredRows scattered_rows(int snapshot)
{
    ScatteredRows r;
    for (int i = 0; i < kScattered; ++i)
    {
        r.particles.push_back(i);
    }
    std::sort(r.particles.begin(), r.particles.end(),
              [](int x, int y) { return scattered_gid(x) < scattered_gid(y); });
    const auto pairs = scattered_pairs();
    std::vector<std::pair<std::pair<GlobalId, GlobalId>, std::size_t>> keyed;
    for (std::size_t k = 0; k < pairs.size(); ++k)
    {
        if (scattered_intact(k, snapshot))
        {
            const GlobalId gi = scattered_gid(pairs[k].first);
            const GlobalId gj = scattered_gid(pairs[k].second);
            keyed.push_back({{std::min(gi, gj), std::max(gi, gj)}, k});
        }
    }
    std::sort(keyed.begin(), keyed.end());
    for (const auto& [key, k] : keyed)
    {
        auto [i, j] = pairs[k];
        if (scattered_gid(i) > scattered_gid(j))
        {
            std::swap(i, j);
        }
        r.bonds.push_back(k);
        r.ends.emplace_back(i, j);
    }
    return r;
}

void expect_scattered(const std::filesystem::path& h5, const std::string& group_name, double shift,
                      int snapshot)
{
    stalkdem::h5::File file{H5Fopen(h5.c_str(), H5F_ACC_RDONLY, H5P_DEFAULT)};
    ASSERT_TRUE(file.valid()) << h5;
    const std::string g = group_name + "/";
    const std::array<double, 3> kVelocityScale{0.1, 0.2, 0.3}; // as push_particle sets them
    const ScatteredRows want = scattered_rows(snapshot);
    std::map<int, std::int64_t> row_of; // particle index -> expected row
    for (std::size_t r = 0; r < want.particles.size(); ++r)
    {
        row_of[want.particles[r]] = static_cast<std::int64_t>(r);
    }
    std::vector<hsize_t> dims;
    const auto ids = read_dataset<std::uint64_t>(file.get(), g + "id", H5T_NATIVE_UINT64, dims);
    ASSERT_EQ(dims, (std::vector<hsize_t>{kScattered}));
    const auto pos = read_dataset<double>(file.get(), g + "position", H5T_NATIVE_DOUBLE, dims);
    ASSERT_EQ(dims, (std::vector<hsize_t>{kScattered, 3}));
    const auto vel = read_dataset<double>(file.get(), g + "velocity", H5T_NATIVE_DOUBLE, dims);
    ASSERT_EQ(dims, (std::vector<hsize_t>{kScattered, 3}));
    const auto rad = read_dataset<double>(file.get(), g + "radius", H5T_NATIVE_DOUBLE, dims);
    ASSERT_EQ(dims, (std::vector<hsize_t>{kScattered}));
    const auto mat = read_dataset<std::int32_t>(file.get(), g + "material", H5T_NATIVE_INT32, dims);
    ASSERT_EQ(dims, (std::vector<hsize_t>{kScattered}));
    const auto vtx =
        read_dataset<std::int64_t>(file.get(), g + "vertex_index", H5T_NATIVE_INT64, dims);
    ASSERT_EQ(dims, (std::vector<hsize_t>{kScattered}));
    for (std::size_t r = 0; r < want.particles.size(); ++r)
    {
        const int i = want.particles[r];
        EXPECT_EQ(ids[r], scattered_gid(i)) << "row " << r;
        if (r > 0)
        {
            EXPECT_LT(ids[r - 1], ids[r]) << "ids must increase, row " << r;
        }
        EXPECT_EQ(mat[r], i % 3) << "row " << r;
        EXPECT_DOUBLE_EQ(rad[r], 0.001 * (i + 1)) << "row " << r;
        EXPECT_EQ(vtx[r], static_cast<std::int64_t>(r));
        for (int c = 0; c < 3; ++c)
        {
            const auto u = 3 * r + static_cast<std::size_t>(c);
            EXPECT_DOUBLE_EQ(pos[u], position_of(i, shift)[c]) << "row " << r << " comp " << c;
            EXPECT_DOUBLE_EQ(vel[u], kVelocityScale[static_cast<std::size_t>(c)] * i)
                << "row " << r << " comp " << c;
        }
    }
    const auto m = static_cast<hsize_t>(want.bonds.size());
    const auto bids =
        read_dataset<std::uint64_t>(file.get(), g + "bond_ids", H5T_NATIVE_UINT64, dims);
    ASSERT_EQ(dims, (std::vector<hsize_t>{m, 2}));
    const auto conn =
        read_dataset<std::int64_t>(file.get(), g + "bond_connectivity", H5T_NATIVE_INT64, dims);
    ASSERT_EQ(dims, (std::vector<hsize_t>{m, 2}));
    const auto sigma =
        read_dataset<double>(file.get(), g + "bond_sigma_max", H5T_NATIVE_DOUBLE, dims);
    ASSERT_EQ(dims, (std::vector<hsize_t>{m}));
    const auto shear =
        read_dataset<double>(file.get(), g + "bond_shear_force", H5T_NATIVE_DOUBLE, dims);
    ASSERT_EQ(dims, (std::vector<hsize_t>{m, 3}));
    for (std::size_t j = 0; j < want.bonds.size(); ++j)
    {
        const auto [a, b] = want.ends[j];
        const double kd = static_cast<double>(want.bonds[j]);
        EXPECT_EQ(bids[2 * j], scattered_gid(a)) << "bond row " << j;
        EXPECT_EQ(bids[2 * j + 1], scattered_gid(b)) << "bond row " << j;
        EXPECT_EQ(conn[2 * j], row_of[a]) << "bond row " << j;
        EXPECT_EQ(conn[2 * j + 1], row_of[b]) << "bond row " << j;
        EXPECT_DOUBLE_EQ(sigma[j], 1.0e6 * (kd + 1.0)) << "bond row " << j;
        EXPECT_DOUBLE_EQ(shear[3 * j + 1], kd) << "bond row " << j;
    }
}

/// Writes the scattered model at steps 5 and 15 into \p dir and checks both on rank 0.
void check_scattered(const std::filesystem::path& dir)
{
    SnapshotWriter writer(MPI_COMM_WORLD, dir);
    for (const int snapshot : {0, 1})
    {
        const auto [p, b] = scattered_local(scattered_owner, 11, 2.0e-3 * snapshot, snapshot);
        writer.write(5 + 10 * snapshot, 1.0e-4 * (1 + snapshot), p, b);
    }
    if (world_rank() != 0)
    {
        return;
    }
    expect_scattered(writer.h5_path(), "/step_0000000005", 0.0, 0);
    expect_scattered(writer.h5_path(), "/step_0000000015", 2.0e-3, 1);
}

TEST(SnapshotWriter, RowsAreSortedByGidWhateverTheOwnershipAndStoreOrder)
{
    const SharedTempDir dir("snapshot_scattered");
    ASSERT_FALSE(dir.path().empty());
    check_scattered(dir.path());
}

TEST(SnapshotWriter, AllScatteredParticlesOnOneRankGiveTheSameRows)
{
    // Every particle on the last rank, stored in another shuffled order: the other ranks write
    // nothing, and the file must read exactly as with the interleaved owners.
    const SharedTempDir dir("snapshot_scattered_one");
    ASSERT_FALSE(dir.path().empty());
    SnapshotWriter writer(MPI_COMM_WORLD, dir.path());
    const int last = world_size() - 1;
    const auto [p, b] = scattered_local([last](int) { return last; }, 3, 0.0, 0);
    writer.write(5, 1.0e-4, p, b);
    if (world_rank() == 0)
    {
        expect_scattered(writer.h5_path(), "/step_0000000005", 0.0, 0);
    }
}

TEST(SnapshotWriter, ScatteredModelIntoFolder)
{
    // With STALKDEM_SNAPSHOT_OUT set, the file is written there and kept, for readers run on
    // another number of ranks (tests/parallel/snapshot_ranks.sh); otherwise into a temp folder.
    const char* out = std::getenv("STALKDEM_SNAPSHOT_OUT");
    if (out == nullptr || *out == '\0')
    {
        const SharedTempDir dir("snapshot_scattered_out");
        ASSERT_FALSE(dir.path().empty());
        check_scattered(dir.path());
        return;
    }
    const std::filesystem::path dir(out);
    if (world_rank() == 0)
    {
        std::error_code ec;
        std::filesystem::create_directories(dir, ec);
    }
    MPI_Barrier(MPI_COMM_WORLD);
    check_scattered(dir);
}

TEST(SnapshotWriter, AParticleOwnedTwiceThrowsOnEveryRank)
{
    const SharedTempDir dir("snapshot_owned_twice");
    ASSERT_FALSE(dir.path().empty());
    SnapshotWriter writer(MPI_COMM_WORLD, dir.path());
    ParticleStore p;
    if (world_rank() == 0)
    {
        push_particle(p, 1, 0.0);
    }
    push_particle(p, 1, 0.0); // on every rank: twice on rank 0, once per rank elsewhere
    p.n_owned = p.size();
    try
    {
        writer.write(0, 0.0, p, BondStore{});
        ADD_FAILURE() << "expected std::runtime_error";
    }
    catch (const std::runtime_error& e)
    {
        EXPECT_NE(std::string(e.what()).find("owned more than once"), std::string::npos)
            << e.what();
    }
}

} // namespace
