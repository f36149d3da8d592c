# Every tests/unit/*.cpp and tests/verification/*.cpp is one GoogleTest executable; each TEST
# becomes its own ctest entry (gtest_discover_tests), labelled by its folder.
find_package(GTest REQUIRED)
include(GoogleTest)

function(stalkdem_add_gtests folder label)
  file(GLOB _srcs CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/${folder}/*.cpp)
  foreach(_src ${_srcs})
    get_filename_component(_name ${_src} NAME_WE)
    add_executable(${_name} ${_src})
    target_link_libraries(${_name} PRIVATE stalkdem_driver stalkdem_decomposition stalkdem_core GTest::gtest_main stalkdem_warnings HDF5::HDF5)
    target_include_directories(${_name} PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
    target_compile_definitions(${_name} PRIVATE
      STALKDEM_SOURCE_DIR="${PROJECT_SOURCE_DIR}" STALKDEM_BINARY_DIR="${PROJECT_BINARY_DIR}")
    gtest_discover_tests(${_name} PROPERTIES LABELS ${label} DISCOVERY_TIMEOUT 60)
  endforeach()
endfunction()

stalkdem_add_gtests(unit unit)
stalkdem_add_gtests(verification verification)

# MPI tests: every tests/parallel/*.cpp is one GoogleTest executable with an MPI main
# (support/mpi_gtest_main.cpp), run by ctest under mpiexec on 1, 2, 3 and 4 ranks as
# <name>_np<N>. Every tests/parallel/*.sh is one ctest entry, called with the stalkdem
# executable, the source folder, the build folder and the mpiexec command.
find_program(STALKDEM_MPIEXEC NAMES mpiexec REQUIRED)
# --allow-run-as-root: CI and fresh machines run as root; the flag is harmless otherwise.
set(STALKDEM_MPIEXEC_FLAGS --oversubscribe --allow-run-as-root)
file(GLOB _par_srcs CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/parallel/*.cpp)
foreach(_src ${_par_srcs})
  get_filename_component(_name ${_src} NAME_WE)
  add_executable(${_name} ${_src} ${CMAKE_CURRENT_SOURCE_DIR}/support/mpi_gtest_main.cpp)
  target_link_libraries(${_name} PRIVATE stalkdem_driver stalkdem_decomposition stalkdem_core GTest::gtest stalkdem_warnings HDF5::HDF5)
  target_include_directories(${_name} PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
  target_compile_definitions(${_name} PRIVATE
    STALKDEM_SOURCE_DIR="${PROJECT_SOURCE_DIR}" STALKDEM_BINARY_DIR="${PROJECT_BINARY_DIR}")
  foreach(_np 1 2 3 4)
    add_test(NAME ${_name}_np${_np}
             COMMAND ${STALKDEM_MPIEXEC} ${STALKDEM_MPIEXEC_FLAGS} -n ${_np} $<TARGET_FILE:${_name}>)
    set_tests_properties(${_name}_np${_np} PROPERTIES LABELS parallel PROCESSORS ${_np} TIMEOUT 600)
  endforeach()
endforeach()
file(GLOB _par_sh CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/parallel/*.sh)
foreach(_t ${_par_sh})
  get_filename_component(_name ${_t} NAME_WE)
  string(REPLACE ";" " " _mpiexec "${STALKDEM_MPIEXEC};${STALKDEM_MPIEXEC_FLAGS}")
  add_test(NAME parallel_${_name}
           COMMAND bash ${_t} $<TARGET_FILE:stalkdem> ${PROJECT_SOURCE_DIR} ${PROJECT_BINARY_DIR} "${_mpiexec}")
  set_tests_properties(parallel_${_name} PROPERTIES LABELS parallel PROCESSORS 4 TIMEOUT 600)
endforeach()

# Command-line and deck-validation tests drive the real executable.
file(GLOB _cli_tests CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/cli/*.sh)
foreach(_t ${_cli_tests})
  get_filename_component(_name ${_t} NAME_WE)
  add_test(NAME cli_${_name} COMMAND bash ${_t} $<TARGET_FILE:stalkdem> ${PROJECT_SOURCE_DIR})
  set_tests_properties(cli_${_name} PROPERTIES LABELS cli)
endforeach()

add_test(NAME layering COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/check_layering.sh ${PROJECT_SOURCE_DIR})
set_tests_properties(layering PROPERTIES LABELS unit)

add_test(NAME format COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/check_format.sh ${PROJECT_SOURCE_DIR})
set_tests_properties(format PROPERTIES LABELS unit)

if(STALKDEM_BUILD_BENCHMARKS)
  add_subdirectory(benchmarks)
endif()
