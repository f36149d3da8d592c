# The src/ module: particles, contact and bond kernels, integrator, neighbours, run driver,
# deck parsing, output and the CLI. Physics kernels (physics/) include nothing from MPI or
# HDF5; tests/check_layering.sh asserts that.
file(GLOB_RECURSE STALKDEM_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
list(FILTER STALKDEM_SOURCES EXCLUDE REGEX ".*/app/main\\.cpp$")

add_library(stalkdem_core STATIC ${STALKDEM_SOURCES})
target_include_directories(stalkdem_core PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(stalkdem_core
  PUBLIC stalkdem_mesh Eigen3::Eigen MPI::MPI_CXX fmt::fmt
  PRIVATE toml11::toml11 spdlog::spdlog HDF5::HDF5 stalkdem_warnings)
target_compile_definitions(stalkdem_core PUBLIC STALKDEM_VERSION="${PROJECT_VERSION}")

add_executable(stalkdem app/main.cpp)
target_link_libraries(stalkdem PRIVATE stalkdem_core CLI11::CLI11 spdlog::spdlog stalkdem_warnings)
set_target_properties(stalkdem PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR})
