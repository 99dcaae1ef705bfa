# Multi-process testbed runs: real `dofc testbed run` processes on DDS, each test in its own
# temporary directory; the launcher picks a unique domain and partition per run.
add_executable(dofc_testbed_test testbed_test.cc)
target_link_libraries(dofc_testbed_test PRIVATE dofc::sim GTest::gtest_main GTest::gmock
                      nlohmann_json::nlohmann_json)
target_include_directories(dofc_testbed_test PRIVATE ${PROJECT_SOURCE_DIR}/tests/support
                           ${PROJECT_SOURCE_DIR}/nodes)
target_compile_definitions(dofc_testbed_test PRIVATE DOFC_BINARY="$<TARGET_FILE:dofc>"
                           DOFC_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
add_dependencies(dofc_testbed_test dofc)
dofc_target_defaults(dofc_testbed_test)
gtest_discover_tests(dofc_testbed_test TEST_PREFIX "testbed." PROPERTIES TIMEOUT 300
                     DISCOVERY_TIMEOUT 60)
