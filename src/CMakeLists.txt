# The src/ module: particles, contact and bond kernels, integrator, neighbours, run driver,
# deck parsing, output and the CLI. Physics kernels (physics/) include nothing from MPI or
# HDF5; tests/check_layering.sh asserts that.
file(GLOB_RECURSE STALKDEM_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
list(FILTER STALKDEM_SOURCES EXCLUDE REGEX ".*/app/main\\.cpp$")
# The run driver sits above the communication layer (decomposition/), which sits above the
# simulation state: it is its own library so that the dependencies point one way.
list(FILTER STALKDEM_SOURCES EXCLUDE REGEX ".*/driver/.*\\.cpp$")

add_library(stalkdem_core STATIC ${STALKDEM_SOURCES})
target_include_directories(stalkdem_core PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(stalkdem_core
  PUBLIC stalkdem_mesh Eigen3::Eigen MPI::MPI_CXX fmt::fmt
  PRIVATE toml11::toml11 spdlog::spdlog HDF5::HDF5 stalkdem_warnings)
target_compile_definitions(stalkdem_core PUBLIC STALKDEM_VERSION="${PROJECT_VERSION}")

file(GLOB STALKDEM_DRIVER_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/driver/*.cpp)
add_library(stalkdem_driver STATIC ${STALKDEM_DRIVER_SOURCES})
target_link_libraries(stalkdem_driver
  PUBLIC stalkdem_decomposition stalkdem_core
  PRIVATE spdlog::spdlog HDF5::HDF5 stalkdem_warnings)

add_executable(stalkdem app/main.cpp)
target_link_libraries(stalkdem PRIVATE stalkdem_driver CLI11::CLI11 spdlog::spdlog stalkdem_warnings)
# `stalkdem gap` runs the diagnosis script of the tree it was built from.
target_compile_definitions(stalkdem PRIVATE STALKDEM_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
set_target_properties(stalkdem PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR})
