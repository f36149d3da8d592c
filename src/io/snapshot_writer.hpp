#pragma once
/// \file
/// Parallel snapshot output: one HDF5 file (dir/snapshots.h5) that every rank writes its slice
/// of, plus an XDMF index (dir/snapshots.xdmf) so ParaView shows particles and bonds over time
/// and h5py (postproc/stalkdem_h5.py) reads the same file without any XDMF knowledge.
///
/// Layout of one snapshot, group /step_<10-digit step> (attributes time [s], step):
///   id (uint64, N), material (int32, N), radius (N, m), position, velocity, angular_velocity,
///   force (N x 3), vertex_index (int64, N: 0..N-1, one vertex cell per particle for XDMF),
///   bond_ids (uint64, M x 2), bond_connectivity (int64, M x 2, rows into the particle arrays),
///   bond_normal_force, bond_shear_force (M x 3, N), bond_sigma_max, bond_tau_max (M, Pa).
/// N and M count owned particles and intact bonds over all ranks. Particle rows are sorted by
/// gid and bond rows by (gid_a, gid_b) over all ranks, so the file is the same whatever the rank
/// count and whatever order the ranks hold their particles in, and a reader on K ranks can take
/// contiguous row slices (postproc/parallel_read.py). Each rank writes its rows at their sorted
/// places with one collective write per dataset (a hyperslab for one contiguous run of rows, a
/// point selection otherwise); the rows are found from a table of every owned gid with its bond
/// count, gathered on every rank at each output step (16 bytes per particle).
///
/// This header deliberately does not include hdf5.h: HDF5 is a private dependency of the core.

#include "particles/bond_store.hpp"
#include "particles/particle_store.hpp"

#include <mpi.h>

#include <cstdint>
#include <filesystem>
#include <map>

namespace stalkdem
{

class SnapshotWriter
{
  public:
    /// comm: communicator of the ranks that own particles; dir: output folder (exists).
    /// The communicator must outlive the writer (it is used, not duplicated).
    SnapshotWriter(MPI_Comm comm, std::filesystem::path dir);

    /// Collective. Writes owned particles [0,n_owned) and the intact bonds owned by this rank
    /// into a new group of dir/snapshots.h5 and rewrites dir/snapshots.xdmf.
    ///
    /// A bond is owned by the rank that owns its particle a (the one with gid_a), so a bond
    /// stored on two ranks (once with a ghost as a) is written exactly once. Particle b may be
    /// a ghost here: its row is looked up among the owned particles of all ranks. Throws
    /// std::runtime_error, on every rank alike, when a gid is owned by two ranks (or twice).
    /// The first write of a writer creates (truncates) the file unless resume() found one;
    /// later writes reopen it, and a step written twice replaces the earlier group. The file is
    /// closed after every call so that a killed run leaves a readable file. Throws
    /// std::runtime_error naming the path when HDF5 or the file system fails, when store arrays are
    /// shorter than their counts, or when a bond's partner is owned by no rank. Input checks and
    /// the XDMF result are agreed on by all ranks first, so those throw on every rank alike.
    void write(std::int64_t step, double time, const ParticleStore& p, const BondStore& b);

    /// Collective. Continues the snapshots of an earlier run in the same folder, for a restart
    /// from the checkpoint of step \p after_step: a killed run may have written snapshots past
    /// that step, so every /step_<n> with n > after_step is deleted from dir/snapshots.h5. The
    /// steps left are taken into the index, dir/snapshots.xdmf is rewritten (atomically) for
    /// them, and the next write() reopens the file instead of truncating it.
    /// Without dir/snapshots.h5 it does nothing (the next write creates the file as usual).
    /// Rank 0 alone reads the file (serial HDF5 driver). Throws std::runtime_error naming the
    /// path, on every rank alike, when the file is not HDF5, cannot be opened for writing, or
    /// holds anything but step groups with their time and step attributes and particle and
    /// bond datasets; that is checked before anything is deleted, so such a file is left as it
    /// was.
    void resume(std::int64_t after_step);

    /// Path of the HDF5 file (dir/snapshots.h5).
    const std::filesystem::path& h5_path() const { return h5_path_; }
    /// Path of the XDMF index (dir/snapshots.xdmf).
    const std::filesystem::path& xdmf_path() const { return xdmf_path_; }

  private:
    /// What the XDMF index needs to know about one snapshot already in the file.
    struct StepInfo
    {
        double time;
        std::uint64_t n_particles;
        std::uint64_t n_bonds;
    };

    void write_xdmf() const;

    MPI_Comm comm_;
    int rank_ = 0;
    std::filesystem::path dir_;
    std::filesystem::path h5_path_;
    std::filesystem::path xdmf_path_;
    bool file_created_ = false;
    std::map<std::int64_t, StepInfo> steps_; ///< every snapshot in the file, by step
};

} // namespace stalkdem
