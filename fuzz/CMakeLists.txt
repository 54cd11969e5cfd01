# libFuzzer targets (clang only; see fuzz_flags.cmake). Each runs briefly over its checked-in seed corpus as a
# CTest test (fuzz_<name>); every crash found becomes a regression test in tests/.
set(MQ_FUZZ_SECONDS 20 CACHE STRING "Seconds each fuzzer runs in its CTest test")

function(mq_fuzzer name)
  add_executable(${name}_fuzzer ${name}_fuzzer.cpp)
  target_include_directories(${name}_fuzzer PRIVATE ${PROJECT_SOURCE_DIR}/engine/src ${MQ_XSIMD_INCLUDE_DIRS})
  target_compile_options(${name}_fuzzer PRIVATE ${MQ_ARCH_FLAGS} ${MQ_WARNING_FLAGS} -fsanitize=fuzzer)
  target_link_options(${name}_fuzzer PRIVATE -fsanitize=fuzzer)
  target_link_libraries(${name}_fuzzer PRIVATE ${ARGN})
  # Fuzz a scratch copy of the corpus so new inputs never land in the source tree.
  add_test(NAME fuzz_${name}
    COMMAND ${CMAKE_COMMAND} -E env ASAN_OPTIONS=detect_leaks=1 LSAN_OPTIONS=suppressions=${PROJECT_SOURCE_DIR}/tools/lsan.supp
      sh -c "rm -rf corpus_${name} && cp -r ${CMAKE_CURRENT_SOURCE_DIR}/corpus/${name} corpus_${name} && \
             $<TARGET_FILE:${name}_fuzzer> -max_total_time=${MQ_FUZZ_SECONDS} -timeout=10 -rss_limit_mb=2048 -max_len=65536 \
             corpus_${name}"
    WORKING_DIRECTORY ${CMAKE_CURRENT_BINARY_DIR})
  # -max_total_time is only checked between inputs: -timeout (seconds per input) turns a hang into a report.
  set_tests_properties(fuzz_${name} PROPERTIES TIMEOUT 300)
endfunction()

mq_fuzzer(tree_loader meshquery::engine)   # the tree-file loader, then queries on what it accepts
mq_fuzzer(tree_query meshquery::engine)    # queries on a loaded fuzzed tree, compared with the naive baseline
mq_fuzzer(off_reader meshquery::import)    # our OFF parser alone
mq_fuzzer(ply_reader meshquery::import)    # our PLY parser alone (ascii, binary little and big endian)
mq_fuzzer(mesh_import meshquery::import)   # import_mesh along the CLI's path: OFF, OBJ, PLY, STL, glTF, GLB
