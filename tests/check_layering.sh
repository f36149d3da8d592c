#!/usr/bin/env bash
# Physics kernels are pure: nothing under src/physics may include MPI, HDF5, TOML, logging or
# the particle/simulation stores beyond the plain value types. Fails listing the offenders.
set -u
src="$1/src"
bad=$(grep -rnE '#include\s*[<"](mpi|hdf5|H5|toml|spdlog|sim/|driver/|io/|deck/|neighbor/)' "$src/physics" || true)
if [ -n "$bad" ]; then
  echo "layering violation in src/physics:"; echo "$bad"; exit 1
fi
bad=$(grep -rnE '#include\s*[<"](sim/|driver/|deck/)' "$src/io" "$src/neighbor" "$src/particles" 2>/dev/null | grep -v 'io/probe_recorder' | grep -v 'sim/state.hpp' || true)
if [ -n "$bad" ]; then
  echo "lower layers include upper ones:"; echo "$bad"; exit 1
fi
# mesh_io/ (geometry, STL, rigid bodies) sits below the simulation: it may use core/ types only,
# and CGAL stays inside its .cpp files.
bad=$(grep -rnE '#include\s*[<"](sim/|driver/|deck/|io/|neighbor/|particles/|physics/|mpi|hdf5|H5)' "$1/mesh_io" || true)
if [ -n "$bad" ]; then
  echo "mesh_io includes upper layers:"; echo "$bad"; exit 1
fi
bad=$(grep -nE '#include\s*[<"]CGAL' "$1"/mesh_io/*.hpp "$src"/*/*.hpp "$src"/*/*.cpp 2>/dev/null || true)
if [ -n "$bad" ]; then
  echo "CGAL outside mesh_io/*.cpp:"; echo "$bad"; exit 1
fi
# decomposition/: the pure part (cell graph, METIS partition, ownership, halo) has no
# simulation, I/O or MPI inside, and metis.h stays in its .cpp files. The communication layer
# (mpi_domain.*, exact_reduce.hpp) may use MPI and the simulation's state and interface (sim/state.hpp,
# sim/state_codec.hpp, sim/parallel_context.hpp), never the time loop, I/O or the driver.
pure=$(ls "$1"/decomposition/*.hpp "$1"/decomposition/*.cpp | grep -vE '/(mpi_domain\.|exact_reduce\.hpp)')
bad=$(grep -nE '#include\s*[<"](sim/|driver/|deck/|io/|mpi|hdf5|H5)' $pure || true)
bad="$bad$(grep -nE '#include\s*[<"]metis' "$1"/decomposition/*.hpp 2>/dev/null || true)"
bad="$bad$(grep -nE '#include\s*[<"](driver/|deck/|io/|hdf5|H5|sim/simulation)' "$1"/decomposition/mpi_domain.* || true)"
if [ -n "$bad" ]; then
  echo "decomposition includes what it must not:"; echo "$bad"; exit 1
fi
# The simulation knows nothing of MPI or of the communication layer that implements its
# ParallelContext: dependencies point from communication to state, not the reverse.
bad=$(grep -rnE '#include\s*[<"](mpi|decomposition/)' "$src/sim" "$src/neighbor" "$src/particles" "$src/physics" || true)
if [ -n "$bad" ]; then
  echo "the simulation includes MPI or the communication layer:"; echo "$bad"; exit 1
fi
echo "layering ok"
