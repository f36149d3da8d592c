#pragma once
/// \file
/// Output of the moving rigid bodies (STL walls: rotors, hammers, pendulums, platens): one HDF5
/// file dir/bodies.h5 with each body's triangles once and its world-frame vertices at every
/// output step, plus an XDMF index dir/bodies.xdmf, so ParaView shows the bodies moving with
/// the particles of snapshots.xdmf and h5py (postproc/stalkdem_h5.py, read_bodies) reads the
/// same file without any XDMF knowledge.
///
/// Layout of bodies.h5 (<body> is the body's group name, see group_names()):
///   /mesh/<body>                     attribute name (the body's own name, fixed-length string)
///   /mesh/<body>/faces               int64, F x 3: rows into that body's vertices
///   /mesh/<body>/reference_vertices  float64, V x 3 (m): the mesh at t = 0 (reference frame)
///   /step_<10-digit step>            attributes time (s), step
///   /step_<...>/<body>               attributes angle (rad), angular_velocity (rad/s),
///                                    force (3, N), torque (3, N m, about the axis point),
///                                    torque_axis (N m), displacement (3, m, of the axis point),
///                                    rotation (3 x 3, row-major) and translation (3, m) of the
///                                    pose x = R x_ref + t
///   /step_<...>/<body>/vertices      float64, V x 3 (m): pose applied to reference_vertices
/// Faces are written once because the meshes are rigid; only vertices change per step.
///
/// The meshes are replicated on every rank, so rank 0 alone writes both files (with the serial
/// HDF5 driver); the other ranks only learn whether it worked, so every rank throws alike.
///
/// This header deliberately does not include hdf5.h: HDF5 is a private dependency of the core.

#include "mesh_io/rigid_body.hpp"

#include <mpi.h>

#include <cstdint>
#include <filesystem>
#include <map>
#include <string>
#include <vector>

namespace stalkdem
{

class BodyWriter
{
  public:
    /// comm: the run's communicator (must outlive the writer: it is used, not duplicated);
    /// dir: output folder (exists by the first write); bodies: fixes the bodies' group names
    /// and mesh sizes, which every later write must match. Touches no file.
    BodyWriter(MPI_Comm comm, const std::filesystem::path& dir, const mesh::BodySystem& bodies);

    /// Collective over comm (one MPI_Bcast); only rank 0 touches the files. Writes the bodies
    /// at their current poses (call bodies.updatePoses(time) first, as the integrator does)
    /// into a new group /step_<step> of bodies.h5 and rewrites bodies.xdmf atomically.
    ///
    /// The first successful write creates (truncates) bodies.h5 and writes /mesh, unless
    /// resume() kept an earlier run's file; later writes reopen it, and a step written twice
    /// replaces the earlier group. The file is closed after every call so that a killed run
    /// leaves a readable file. With no bodies
    /// at all, nothing is written and no file is created.
    /// Throws std::runtime_error naming the path on every rank when HDF5 or the file system
    /// fails, when step < 0, or when \p bodies no longer matches the constructor's (count,
    /// vertex or face numbers) or a face refers to a missing vertex.
    void write(std::int64_t step, double time, const mesh::BodySystem& bodies);

    /// Collective over comm (one MPI_Bcast); only rank 0 touches the files. Continues the body
    /// output of an earlier run in the same folder, for a restart from the checkpoint of step
    /// \p after_step: a killed run may have written steps past it, so every /step_<n> with
    /// n > after_step is deleted from bodies.h5. The steps left are taken into the index,
    /// bodies.xdmf is rewritten (atomically) for them, and the next write() reopens the file
    /// (keeping /mesh) instead of truncating it.
    /// Does nothing when bodies.h5 does not exist, when it holds nothing at all (a run killed
    /// inside its first write: the next write truncates it, losing nothing) or when the writer
    /// has no bodies (write() never creates a file then). Throws std::runtime_error naming the
    /// path on every rank when the file is not HDF5, cannot be opened for writing, or is not
    /// what this writer would have written for these bodies (other group names or mesh sizes,
    /// a step without its time or step attribute or body vertices); that is checked before
    /// anything is deleted, so such a file is left as it was.
    void resume(std::int64_t after_step);

    /// HDF5 group name of each body, in body order: its name with characters other than
    /// letters, digits, '_', '-' and '.' replaced by '_' (a leading '.' too), "body" when
    /// empty, and "_<index>" appended while it clashes with an earlier body's.
    const std::vector<std::string>& group_names() const { return names_; }
    /// Path of the HDF5 file (dir/bodies.h5).
    const std::filesystem::path& h5_path() const { return h5_path_; }
    /// Path of the XDMF index (dir/bodies.xdmf).
    const std::filesystem::path& xdmf_path() const { return xdmf_path_; }

  private:
    /// Rank 0's part of write(); throws on failure.
    void write_on_root(std::int64_t step, double time, const mesh::BodySystem& bodies);
    /// Rank 0's part of resume(); throws on failure.
    void resume_on_root(std::int64_t after_step);
    void write_xdmf() const;

    MPI_Comm comm_;
    int rank_ = 0;
    std::filesystem::path h5_path_;
    std::filesystem::path xdmf_path_;
    std::vector<std::string> names_;
    std::vector<std::size_t> n_vertices_;  ///< per body, fixed by the constructor
    std::vector<std::size_t> n_faces_;     ///< per body, fixed by the constructor
    bool file_created_ = false;            ///< bodies.h5 exists with /mesh (rank 0)
    std::map<std::int64_t, double> steps_; ///< time of every step in the file (rank 0)
};

} // namespace stalkdem
