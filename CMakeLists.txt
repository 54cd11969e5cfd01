cmake_minimum_required(VERSION 3.22)
project(meshquery VERSION 0.1.0 LANGUAGES CXX)

# meshquery: a C++20, data-oriented, SIMD query engine for triangle meshes.
# Options (all OFF/ON defaults chosen for a user building on the machine that runs it):
option(MQ_PORTABLE     "Portable build with an AVX2+FMA baseline instead of -march=native" OFF)
option(MQ_BUILD_TESTS  "Build the doctest suite" ON)
option(MQ_BUILD_BENCH  "Build the Google Benchmark suite" ON)
option(MQ_BUILD_TOOLS  "Build the meshquery command-line tool" ON)
option(MQ_BUILD_FUZZ   "Build libFuzzer targets (needs clang)" OFF)
set(MQ_SANITIZE "" CACHE STRING "Sanitizers to build with: '', 'address;undefined' or 'thread'")

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

list(APPEND CMAKE_MODULE_PATH ${CMAKE_CURRENT_SOURCE_DIR}/cmake)
include(MeshqueryDependencies)   # mq_require(): find_package with a message naming the Debian package

# Instruction set: tuned for this machine by default, AVX2 baseline when portable.
if(MQ_PORTABLE)
  set(MQ_ARCH_FLAGS -mavx2 -mfma -mf16c -mbmi -mbmi2 -mlzcnt -mpopcnt)
else()
  set(MQ_ARCH_FLAGS -march=native)
endif()
set(MQ_WARNING_FLAGS -Wall -Wextra)
# No implicit a*b+c -> fma contraction (GCC contracts by default even in ISO mode): the watertight ray test relies
# on both triangles of a shared edge computing bitwise-negated edge functions, and the SIMD kernels must round
# exactly like the scalar references they are tested against. Explicit fma (simd::fmadd, std::fma) still fuses.
list(APPEND MQ_ARCH_FLAGS -ffp-contract=off)

if(MQ_SANITIZE)
  string(REPLACE ";" "," _mq_san "${MQ_SANITIZE}")
  add_compile_options(-fsanitize=${_mq_san} -fno-omit-frame-pointer -fno-sanitize-recover=all)
  add_link_options(-fsanitize=${_mq_san})
endif()

mq_require(TBB      libtbb-dev)
mq_require(xsimd    libxsimd-dev)
# Debian's xsimd target drags in a bogus -lxtl; meshquery only needs its (header-only) include directory.
get_target_property(MQ_XSIMD_INCLUDE_DIRS xsimd INTERFACE_INCLUDE_DIRECTORIES)

if(MQ_BUILD_FUZZ)
  include(${CMAKE_CURRENT_SOURCE_DIR}/fuzz/fuzz_flags.cmake)  # clang + coverage instrumentation for the fuzzers
endif()
add_subdirectory(engine)

if(MQ_BUILD_TESTS)
  mq_require(doctest doctest-dev)
  enable_testing()
  add_subdirectory(tests)
endif()
if(MQ_BUILD_TOOLS AND EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/tools/CMakeLists.txt)
  add_subdirectory(tools)
endif()
if(MQ_BUILD_BENCH AND EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/bench/CMakeLists.txt)
  add_subdirectory(bench)
endif()
if(MQ_BUILD_FUZZ)
  enable_testing()
  add_subdirectory(fuzz)
endif()
