#!/usr/bin/env bash
# Physics kernels are pure: nothing under src/physics may include MPI, HDF5, TOML, logging or
# the particle/simulation stores beyond the plain value types. Fails listing the offenders.
set -u
src="$1/src"
bad=$(grep -rnE '#include\s*[<"](mpi|hdf5|H5|toml|spdlog|sim/|driver/|io/|deck/|neighbor/)' "$src/physics" || true)
if [ -n "$bad" ]; then
  echo "layering violation in src/physics:"; echo "$bad"; exit 1
fi
bad=$(grep -rnE '#include\s*[<"](sim/|driver/|deck/)' "$src/io" "$src/neighbor" "$src/particles" 2>/dev/null | grep -v 'io/probe_recorder' || true)
if [ -n "$bad" ]; then
  echo "lower layers include upper ones:"; echo "$bad"; exit 1
fi
echo "layering ok"
