# The engine library: public headers in include/meshquery, everything else private in src/.
# Sources are globbed so each concept can live in its own file without touching this list.
file(GLOB_RECURSE MQ_ENGINE_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp)
# Mesh import (Assimp) is its own target, meshquery::import, below: keep it out of the engine.
list(FILTER MQ_ENGINE_SOURCES EXCLUDE REGEX "/src/io/import/")

add_library(engine ${MQ_ENGINE_SOURCES})
add_library(meshquery::engine ALIAS engine)
set_target_properties(engine PROPERTIES OUTPUT_NAME meshquery EXPORT_NAME engine POSITION_INDEPENDENT_CODE ON)
target_compile_features(engine PUBLIC cxx_std_20)
target_include_directories(engine
  PUBLIC  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include> $<INSTALL_INTERFACE:include>
  PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/src ${MQ_XSIMD_INCLUDE_DIRS})
target_compile_options(engine PRIVATE ${MQ_ARCH_FLAGS} ${MQ_WARNING_FLAGS})
# TBB is an implementation detail (no TBB types in the API) but a static library must carry it.
target_link_libraries(engine PUBLIC $<BUILD_INTERFACE:TBB::tbb> $<INSTALL_INTERFACE:TBB::tbb>)
# Tree-file checksums: xxHash's XXH3 used header-only (XXH_INLINE_ALL), so nothing to link.
find_path(MQ_XXHASH_INCLUDE_DIR xxhash.h)
if(NOT MQ_XXHASH_INCLUDE_DIR)
  message(FATAL_ERROR "meshquery needs xxhash.h: install the Debian package 'libxxhash-dev' "
    "(apt-get install libxxhash-dev, or simply run tools/run.sh deps).")
endif()
target_include_directories(engine PRIVATE ${MQ_XXHASH_INCLUDE_DIR})

# meshquery::import: import_mesh (io.hpp) through Assimp. Installed as its own export set: a consumer gets
# meshquery::import when Assimp is installed too, and meshquery::engine never needs Assimp.
mq_require(assimp libassimp-dev)
file(GLOB MQ_IMPORT_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/io/import/*.cpp)
add_library(import STATIC ${MQ_IMPORT_SOURCES})
add_library(meshquery::import ALIAS import)
set_target_properties(import PROPERTIES OUTPUT_NAME meshquery_import POSITION_INDEPENDENT_CODE ON)
target_compile_options(import PRIVATE ${MQ_ARCH_FLAGS} ${MQ_WARNING_FLAGS})
target_include_directories(import PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/src)
target_link_libraries(import PUBLIC engine PRIVATE assimp::assimp)

# Installation and the CMake package: find_package(meshquery CONFIG) -> meshquery::engine
include(GNUInstallDirs)
include(CMakePackageConfigHelpers)
install(TARGETS engine EXPORT meshqueryTargets
  ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR} LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR})
install(DIRECTORY include/meshquery DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
install(EXPORT meshqueryTargets NAMESPACE meshquery:: DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/meshquery)
install(TARGETS import EXPORT meshqueryImportTargets ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR})
install(EXPORT meshqueryImportTargets NAMESPACE meshquery:: DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/meshquery)
configure_package_config_file(${PROJECT_SOURCE_DIR}/cmake/meshqueryConfig.cmake.in
  ${CMAKE_CURRENT_BINARY_DIR}/meshqueryConfig.cmake INSTALL_DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/meshquery)
write_basic_package_version_file(${CMAKE_CURRENT_BINARY_DIR}/meshqueryConfigVersion.cmake COMPATIBILITY SameMinorVersion)
install(FILES ${CMAKE_CURRENT_BINARY_DIR}/meshqueryConfig.cmake ${CMAKE_CURRENT_BINARY_DIR}/meshqueryConfigVersion.cmake
  DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/meshquery)
