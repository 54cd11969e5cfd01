# The meshquery command-line tool: CLI11 (libcli11-dev, header-only), PNG output with stb (libstb-dev,
# header-only use), mesh import through meshquery::import. Uses only the public engine API.
mq_require(CLI11 libcli11-dev)
find_path(MQ_STB_INCLUDE_DIR stb_image_write.h PATH_SUFFIXES stb)
if(NOT MQ_STB_INCLUDE_DIR)
  message(FATAL_ERROR "meshquery's CLI needs stb_image_write.h: install the Debian package 'libstb-dev' "
    "(apt-get install libstb-dev, or simply run tools/run.sh deps).")
endif()

file(GLOB MQ_CLI_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/meshquery/*.cpp)
add_executable(meshquery_cli ${MQ_CLI_SOURCES})
set_target_properties(meshquery_cli PROPERTIES OUTPUT_NAME meshquery)
target_include_directories(meshquery_cli SYSTEM PRIVATE ${MQ_STB_INCLUDE_DIR})
target_compile_options(meshquery_cli PRIVATE ${MQ_ARCH_FLAGS} ${MQ_WARNING_FLAGS})
target_link_libraries(meshquery_cli PRIVATE meshquery::import CLI11::CLI11)

# End-to-end tests of every command against the built binary (tests/test_cli.sh).
if(MQ_BUILD_TESTS)
  add_test(NAME cli COMMAND bash ${PROJECT_SOURCE_DIR}/tests/test_cli.sh $<TARGET_FILE:meshquery_cli>
    ${CMAKE_CURRENT_BINARY_DIR}/cli_check)
endif()

# README's embedding example, extracted at configure time (re-extracted when README.md changes), compiled against
# the engine and run on a tree built by the CLI.
set_property(DIRECTORY APPEND PROPERTY CMAKE_CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/README.md)
file(READ ${PROJECT_SOURCE_DIR}/README.md MQ_README)
set(MQ_EXAMPLE_MARKER "<!-- embedding-example-begin -->\n```cpp\n")
string(LENGTH "${MQ_EXAMPLE_MARKER}" MQ_EXAMPLE_MARKER_LENGTH)
string(FIND "${MQ_README}" "${MQ_EXAMPLE_MARKER}" MQ_EXAMPLE_BEGIN)
string(FIND "${MQ_README}" "```\n<!-- embedding-example-end -->" MQ_EXAMPLE_END)
if(MQ_EXAMPLE_BEGIN LESS 0 OR MQ_EXAMPLE_END LESS MQ_EXAMPLE_BEGIN)
  message(FATAL_ERROR "README.md: the embedding example markers are missing")
endif()
math(EXPR MQ_EXAMPLE_BEGIN "${MQ_EXAMPLE_BEGIN} + ${MQ_EXAMPLE_MARKER_LENGTH}")
math(EXPR MQ_EXAMPLE_LENGTH "${MQ_EXAMPLE_END} - ${MQ_EXAMPLE_BEGIN}")
string(SUBSTRING "${MQ_README}" ${MQ_EXAMPLE_BEGIN} ${MQ_EXAMPLE_LENGTH} MQ_EXAMPLE_SOURCE)
file(CONFIGURE OUTPUT ${CMAKE_CURRENT_BINARY_DIR}/readme_example.cpp CONTENT "${MQ_EXAMPLE_SOURCE}" @ONLY)
add_executable(readme_example ${CMAKE_CURRENT_BINARY_DIR}/readme_example.cpp)
target_compile_options(readme_example PRIVATE ${MQ_WARNING_FLAGS})
target_link_libraries(readme_example PRIVATE meshquery::engine)
if(MQ_BUILD_TESTS)
  add_test(NAME readme_example
    COMMAND sh -c "printf 'OFF\\n6 8 0\\n1 0 0\\n-1 0 0\\n0 1 0\\n0 -1 0\\n0 0 1\\n0 0 -1\\n3 0 2 4\\n3 2 1 4\\n3 1 3 4\\n\
3 3 0 4\\n3 2 0 5\\n3 1 2 5\\n3 3 1 5\\n3 0 3 5\\n' > octahedron.off && \
$<TARGET_FILE:meshquery_cli> build octahedron.off -o octahedron.tree >/dev/null && \
$<TARGET_FILE:readme_example> octahedron.tree"
    WORKING_DIRECTORY ${CMAKE_CURRENT_BINARY_DIR})
  set_tests_properties(readme_example PROPERTIES PASS_REGULAR_EXPRESSION "of 1000 rays hit the 8-triangle mesh")
endif()
