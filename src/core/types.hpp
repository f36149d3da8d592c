#pragma once
/// \file
/// Basic value types shared by every module: 3-vectors, global ids, the error type.

#include <Eigen/Core>

#include <cstdint>
#include <stdexcept>
#include <string>

namespace stalkdem
{

/// A 3-vector in SI units (m, m/s, N, ...). Eigen's fixed-size 3-vector has no alignment
/// requirement, so it can sit in std::vector without an aligned allocator.
using Vec3 = Eigen::Vector3d;

/// Global particle id: the only identity that crosses ranks, restarts and output files.
using GlobalId = std::uint64_t;

/// Error raised for bad user input (deck, command line, files). The message names the
/// file, line and key and says what was expected; main() prints it and exits non-zero.
class InputError : public std::runtime_error
{
  public:
    using std::runtime_error::runtime_error;
};

} // namespace stalkdem
