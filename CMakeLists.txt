cmake_minimum_required(VERSION 3.25)
project(stalkdem VERSION 0.1.0 LANGUAGES C CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

option(STALKDEM_WERROR "Treat compiler warnings as errors" OFF)
option(STALKDEM_BUILD_TESTS "Build the test suite" ON)
option(STALKDEM_BUILD_BENCHMARKS "Build Google Benchmark micro-benchmarks" ON)

# Every dependency is a Debian 12 package (runs/setup.sh installs them); nothing is fetched.
find_package(MPI REQUIRED COMPONENTS C CXX)
find_package(Eigen3 3.4 REQUIRED NO_MODULE)
find_package(toml11 REQUIRED)
find_package(CLI11 REQUIRED)
find_package(fmt REQUIRED)
find_package(spdlog REQUIRED)
set(HDF5_PREFER_PARALLEL ON)
find_package(HDF5 REQUIRED COMPONENTS C)
if(NOT HDF5_IS_PARALLEL)
  message(FATAL_ERROR "stalkdem needs parallel HDF5 (Debian: libhdf5-openmpi-dev); found a serial build")
endif()

add_library(stalkdem_warnings INTERFACE)
target_compile_options(stalkdem_warnings INTERFACE -Wall -Wextra -Wpedantic -Wshadow
                       $<$<BOOL:${STALKDEM_WERROR}>:-Werror>)

add_subdirectory(mesh_io)
add_subdirectory(decomposition)
add_subdirectory(src)
if(STALKDEM_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
