# The mesh_io/ module: STL input and output through CGAL, AABB proximity queries, rigid bodies
# and their motion, and the parametric fixture generators. CGAL stays inside this module's .cpp
# files: its headers never reach src/, which sees plain arrays (TriangleMesh).
find_package(CGAL REQUIRED)
file(GLOB STALKDEM_MESH_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)

add_library(stalkdem_mesh STATIC ${STALKDEM_MESH_SOURCES})
target_include_directories(stalkdem_mesh PUBLIC ${PROJECT_SOURCE_DIR} ${PROJECT_SOURCE_DIR}/src)
target_link_libraries(stalkdem_mesh
  PUBLIC Eigen3::Eigen fmt::fmt
  PRIVATE CGAL::CGAL spdlog::spdlog stalkdem_warnings)
