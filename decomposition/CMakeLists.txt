# The decomposition/ module: the cell graph of the simulation space and its METIS partition
# (issue 4). Pure computation on plain arrays, no MPI: every rank computes the same partition
# from the same global input (or one rank computes it and the caller broadcasts it). METIS
# stays inside this module's .cpp files: its headers never reach the public headers.
#
# Debian 12's libmetis-dev ships /usr/include/metis.h and libmetis.so but no CMake package.
find_path(METIS_INCLUDE_DIR metis.h)
find_library(METIS_LIBRARY metis)
if(NOT METIS_INCLUDE_DIR OR NOT METIS_LIBRARY)
  message(FATAL_ERROR "stalkdem needs METIS 5 (Debian: apt-get install libmetis-dev); "
                      "metis.h: ${METIS_INCLUDE_DIR}, libmetis: ${METIS_LIBRARY}")
endif()

file(GLOB STALKDEM_DECOMPOSITION_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)

add_library(stalkdem_decomposition STATIC ${STALKDEM_DECOMPOSITION_SOURCES})
target_include_directories(stalkdem_decomposition PUBLIC ${PROJECT_SOURCE_DIR} ${PROJECT_SOURCE_DIR}/src)
target_include_directories(stalkdem_decomposition PRIVATE ${METIS_INCLUDE_DIR})
target_link_libraries(stalkdem_decomposition
  PUBLIC stalkdem_core Eigen3::Eigen MPI::MPI_CXX
  PRIVATE ${METIS_LIBRARY} stalkdem_warnings)
