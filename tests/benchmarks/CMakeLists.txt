# Google Benchmark micro-benchmarks (Debian: libbenchmark-dev). Not tests: nothing here is run
# by ctest. Build and run, from the build directory:
#   cmake --build . --target stalkdem_benchmarks && ./tests/benchmarks/stalkdem_benchmarks
# Each benchmark reports items/s: contacts, bonds, particles or particle-steps per second.
find_package(benchmark REQUIRED)

add_executable(stalkdem_benchmarks
  bench_kernels.cpp
  bench_neighbor.cpp
  bench_step.cpp)
target_link_libraries(stalkdem_benchmarks PRIVATE stalkdem_core benchmark::benchmark_main
                      stalkdem_warnings)
