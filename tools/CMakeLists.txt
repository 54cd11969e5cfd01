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
