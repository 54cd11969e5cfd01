# meshquery_bench: Google Benchmark cases for every query kind, with Embree 3, CGAL and FCL side by side in the
# same binary when they are installed (each is skipped with a notice when absent).
find_package(benchmark CONFIG QUIET)
if(NOT benchmark_FOUND)
  message(STATUS "Google Benchmark not found (Debian package 'libbenchmark-dev'): bench/ is not built")
  return()
endif()

file(GLOB MQB_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
list(REMOVE_ITEM MQB_SOURCES ${CMAKE_CURRENT_SOURCE_DIR}/ref_embree.cpp ${CMAKE_CURRENT_SOURCE_DIR}/ref_embree_tree.cpp
     ${CMAKE_CURRENT_SOURCE_DIR}/ref_cgal.cpp ${CMAKE_CURRENT_SOURCE_DIR}/ref_fcl.cpp)
add_executable(meshquery_bench ${MQB_SOURCES})
target_compile_options(meshquery_bench PRIVATE ${MQ_ARCH_FLAGS} ${MQ_WARNING_FLAGS})
target_link_libraries(meshquery_bench PRIVATE meshquery::engine benchmark::benchmark TBB::tbb)
# The CGAL sample meshes are extracted here at run time (never into the source tree).
target_compile_definitions(meshquery_bench PRIVATE MQB_DATA_DIR="${CMAKE_CURRENT_BINARY_DIR}/data")

# Tree files: the load cases need mq::load_scene (io.hpp, the CLI issue); detected from the header itself.
file(READ ${PROJECT_SOURCE_DIR}/engine/include/meshquery/io.hpp MQB_IO_HPP)
string(FIND "${MQB_IO_HPP}" "Scene load_scene(" MQB_IO_AT)
if(MQB_IO_AT GREATER -1)
  target_compile_definitions(meshquery_bench PRIVATE MQB_HAVE_IO=1)
else()
  message(STATUS "bench: io.hpp has no load_scene yet: tree-file load cases report a skip")
endif()
set_property(DIRECTORY APPEND PROPERTY CMAKE_CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/engine/include/meshquery/io.hpp)

# Embree 3: C API, so it gets the same ISA flags as meshquery.
find_package(embree 3 CONFIG QUIET)
if(embree_FOUND)
  message(STATUS "bench: Embree ${embree_VERSION} found")
  target_sources(meshquery_bench PRIVATE ref_embree.cpp ref_embree_tree.cpp)
  # ref_embree_tree.cpp copies Embree's tree into meshquery's internal node and block layout: the only bench file
  # that sees engine/src.
  set_source_files_properties(ref_embree_tree.cpp PROPERTIES INCLUDE_DIRECTORIES
                              ${PROJECT_SOURCE_DIR}/engine/src)
  target_link_libraries(meshquery_bench PRIVATE embree)
  target_compile_definitions(meshquery_bench PRIVATE MQB_HAVE_EMBREE=1)
else()
  message(STATUS "bench: Embree 3 not found (Debian package 'libembree-dev'): Embree cases skipped")
endif()

# CGAL is header-only and heavy to compile: one translation unit, -O2, the Epick kernel.
find_package(CGAL CONFIG QUIET)
if(CGAL_FOUND)
  message(STATUS "bench: CGAL ${CGAL_VERSION} found")
  target_sources(meshquery_bench PRIVATE ref_cgal.cpp)
  set_source_files_properties(ref_cgal.cpp PROPERTIES COMPILE_OPTIONS "-O2")
  target_link_libraries(meshquery_bench PRIVATE CGAL::CGAL)
  target_compile_definitions(meshquery_bench PRIVATE MQB_HAVE_CGAL=1)
else()
  message(STATUS "bench: CGAL not found (Debian package 'libcgal-dev'): CGAL cases skipped")
endif()

# FCL through pkg-config. Only its include dirs and libraries: its cflags carry -std=c++11. ref_fcl.cpp is built
# without -march=native so the Eigen types it hands to libfcl have the alignment libfcl was compiled with.
find_package(PkgConfig QUIET)
if(PkgConfig_FOUND)
  pkg_check_modules(FCL QUIET fcl)
endif()
if(FCL_FOUND)
  message(STATUS "bench: FCL ${FCL_VERSION} found")
  target_sources(meshquery_bench PRIVATE ref_fcl.cpp)
  target_include_directories(meshquery_bench SYSTEM PRIVATE ${FCL_INCLUDE_DIRS})
  target_link_libraries(meshquery_bench PRIVATE ${FCL_LINK_LIBRARIES})
  target_compile_definitions(meshquery_bench PRIVATE MQB_HAVE_FCL=1 MQB_FCL_VERSION="${FCL_VERSION}")
  set_source_files_properties(ref_fcl.cpp PROPERTIES COMPILE_OPTIONS "-march=x86-64;-mtune=generic")
else()
  message(STATUS "bench: FCL not found (Debian package 'libfcl-dev'): FCL cases skipped")
endif()

# The smoke test CI runs: quick mode (small scenes, 2 iterations per case).
add_test(NAME bench_quick COMMAND meshquery_bench --quick)
set_tests_properties(bench_quick PROPERTIES TIMEOUT 180)
