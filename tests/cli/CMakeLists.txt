# Runs the `dofc` binary as a user would: exit status, stdout and stderr of every bad input.
add_executable(dofc_cli_test cli_test.cc)
target_link_libraries(dofc_cli_test PRIVATE GTest::gtest_main GTest::gmock
                      nlohmann_json::nlohmann_json)
target_compile_definitions(dofc_cli_test PRIVATE DOFC_BINARY="$<TARGET_FILE:dofc>"
                           DOFC_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
target_include_directories(dofc_cli_test PRIVATE ${PROJECT_SOURCE_DIR}/tests/support)
add_dependencies(dofc_cli_test dofc)
dofc_target_defaults(dofc_cli_test)
gtest_discover_tests(dofc_cli_test)
