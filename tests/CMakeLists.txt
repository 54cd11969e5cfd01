# One doctest binary; every tests/*.cpp and tests/support/*.cpp is part of it (one file per area).
file(GLOB MQ_TEST_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp ${CMAKE_CURRENT_SOURCE_DIR}/support/*.cpp)
add_executable(meshquery_tests ${MQ_TEST_SOURCES})
target_include_directories(meshquery_tests PRIVATE ${CMAKE_CURRENT_SOURCE_DIR} ${PROJECT_SOURCE_DIR}/engine/src ${MQ_XSIMD_INCLUDE_DIRS})
target_compile_options(meshquery_tests PRIVATE ${MQ_ARCH_FLAGS} ${MQ_WARNING_FLAGS})
target_link_libraries(meshquery_tests PRIVATE meshquery::engine doctest::doctest TBB::tbb)
target_link_libraries(meshquery_tests PRIVATE meshquery::import)  # import_mesh tests (test_io.cpp)
add_test(NAME unit COMMAND meshquery_tests)

# Installs the engine into a scratch prefix and builds a separate consumer project against it with
# find_package(meshquery CONFIG), then runs it.
if(NOT MQ_SANITIZE)
  add_test(NAME install_consumer
    COMMAND ${CMAKE_COMMAND}
      -DMQ_BUILD_DIR=${PROJECT_BINARY_DIR} -DMQ_CONSUMER_SRC=${CMAKE_CURRENT_SOURCE_DIR}/consumer
      -DMQ_WORK_DIR=${CMAKE_CURRENT_BINARY_DIR}/consumer_check -DMQ_CONFIG=$<CONFIG>
      -P ${CMAKE_CURRENT_SOURCE_DIR}/consumer/check_install.cmake)
endif()
