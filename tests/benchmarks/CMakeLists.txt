# Google Benchmark micro-benchmarks (Debian: libbenchmark-dev). Not tests: nothing here is run
# by ctest. Build and run, from the build directory:
#   cmake --build . --target stalkdem_benchmarks && ./tests/benchmarks/stalkdem_benchmarks
# Each benchmark reports items/s: contacts, bonds, particles or particle-steps per second.
find_package(benchmark REQUIRED)

add_executable(stalkdem_benchmarks
  bench_kernels.cpp
  bench_neighbor.cpp
  bench_step.cpp)
target_link_libraries(stalkdem_benchmarks PRIVATE stalkdem_driver stalkdem_decomposition stalkdem_core benchmark::benchmark_main
                      stalkdem_warnings)

# Not a Google Benchmark: a plain program that estimates the ghost communication volume of the
# MPI decomposition (partition + halo lists, no MPI) for weak- and strong-scaling layouts and
# prints Markdown tables (README.md, "Parallel runs and scaling"). From the build directory:
#   cmake --build . --target stalkdem_halo_volume && ./tests/benchmarks/stalkdem_halo_volume
add_executable(stalkdem_halo_volume bench_halo_volume.cpp)
target_link_libraries(stalkdem_halo_volume PRIVATE stalkdem_decomposition stalkdem_core stalkdem_warnings)
