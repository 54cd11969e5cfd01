# Included by the top-level CMakeLists.txt before the engine when MQ_BUILD_FUZZ is ON: libFuzzer needs clang, and
# every library the fuzzers link is built with coverage instrumentation (-fsanitize=fuzzer-no-link).
# Configure e.g.:
#   cmake -S . -B build-fuzz -DCMAKE_CXX_COMPILER=clang++ -DMQ_BUILD_FUZZ=ON -DMQ_SANITIZE="address;undefined" \
#         -DMQ_BUILD_TESTS=OFF -DMQ_BUILD_TOOLS=OFF -DMQ_BUILD_BENCH=OFF
if(NOT CMAKE_CXX_COMPILER_ID MATCHES "Clang")
  message(FATAL_ERROR "MQ_BUILD_FUZZ needs clang (Debian packages 'clang' and 'libclang-rt-14-dev'): "
    "configure with -DCMAKE_CXX_COMPILER=clang++, or run tools/run.sh fuzz")
endif()
add_compile_options(-fsanitize=fuzzer-no-link)
# The conventional libFuzzer macro: the tree loader then skips checksum comparisons (tree_reader.cpp), so mutated
# inputs exercise the structural validation and the queries rather than all failing a checksum.
add_compile_definitions(FUZZING_BUILD_MODE_UNSAFE_FOR_PRODUCTION)
