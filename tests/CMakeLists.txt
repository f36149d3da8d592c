# Every tests/unit/*.cpp and tests/verification/*.cpp is one GoogleTest executable; each TEST
# becomes its own ctest entry (gtest_discover_tests), labelled by its folder.
find_package(GTest REQUIRED)
include(GoogleTest)

function(stalkdem_add_gtests folder label)
  file(GLOB _srcs CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/${folder}/*.cpp)
  foreach(_src ${_srcs})
    get_filename_component(_name ${_src} NAME_WE)
    add_executable(${_name} ${_src})
    target_link_libraries(${_name} PRIVATE stalkdem_core stalkdem_decomposition GTest::gtest_main stalkdem_warnings HDF5::HDF5)
    target_include_directories(${_name} PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
    target_compile_definitions(${_name} PRIVATE
      STALKDEM_SOURCE_DIR="${PROJECT_SOURCE_DIR}" STALKDEM_BINARY_DIR="${PROJECT_BINARY_DIR}")
    gtest_discover_tests(${_name} PROPERTIES LABELS ${label} DISCOVERY_TIMEOUT 60)
  endforeach()
endfunction()

stalkdem_add_gtests(unit unit)
stalkdem_add_gtests(verification verification)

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
