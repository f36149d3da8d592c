#pragma once
/// \file
/// Checkpoint files: the whole SimulationState in one HDF5 file, written atomically (to
/// FILE.tmp, flushed to disk, then renamed over FILE), so a run killed while writing keeps its
/// last good checkpoint. Every array is keyed by global ids; the layout is in
/// postproc/FORMAT.md ("Checkpoints").

#include "sim/state.hpp"

#include <filesystem>
#include <string>

namespace stalkdem::io
{

/// Writes `s`; `deck` (the deck file name) is stored for messages. Throws std::runtime_error
/// naming the file when HDF5 or the file system fails.
void writeCheckpoint(const std::filesystem::path& file, const SimulationState& s,
                     const std::string& deck);

/// Reads a checkpoint. Throws InputError naming the file when it is missing, not a stalkdem
/// checkpoint, of another format version, or incomplete.
SimulationState readCheckpoint(const std::filesystem::path& file);

} // namespace stalkdem::io
