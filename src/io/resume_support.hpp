#pragma once
/// \file
/// Pieces the snapshot writers share when they resume a file after a restart: reading back
/// what an earlier run wrote (a missing or odd item means the file is not ours), and handing
/// rank 0's verdict to every rank so that all throw alike.

#include "io/h5_handles.hpp"

#include <mpi.h>

#include <filesystem>
#include <stdexcept>
#include <string>

namespace stalkdem::h5
{

/// The error for a file that is not what `kind` says ("snapshot file", ...).
inline std::runtime_error notOurs(const std::filesystem::path& path, const std::string& kind,
                                  const std::string& why)
{
    return std::runtime_error("cannot resume '" + path.string() + "': not a stalkdem " + kind +
                              " (" + why + ")");
}

/// A scalar attribute; one that is missing or not scalar means the file is not a `kind`.
template <class T>
T readScalarAttribute(hid_t obj, const char* name, hid_t mem_type, const std::string& where,
                      const std::filesystem::path& path, const std::string& kind)
{
    const std::string what = where + "@" + name;
    const htri_t exists = H5Aexists(obj, name);
    check(exists, "look up attribute " + what, path);
    if (exists == 0)
        throw notOurs(path, kind, "no attribute " + what);
    auto attr = checked<Attribute>(H5Aopen(obj, name, H5P_DEFAULT), "open " + what, path);
    auto space = checked<Dataspace>(H5Aget_space(attr.get()), "read " + what, path);
    if (H5Sget_simple_extent_npoints(space.get()) != 1)
        throw notOurs(path, kind, "attribute " + what + " is not a scalar");
    T value{};
    check(H5Aread(attr.get(), mem_type, &value), "read attribute " + what, path);
    return value;
}

/// Collective: rank 0's text (empty: success) on every rank.
inline std::string broadcastText(MPI_Comm comm, std::string text)
{
    int length = static_cast<int>(text.size());
    MPI_Bcast(&length, 1, MPI_INT, 0, comm);
    text.resize(static_cast<std::size_t>(length));
    if (length > 0)
        MPI_Bcast(text.data(), length, MPI_CHAR, 0, comm);
    return text;
}

} // namespace stalkdem::h5
