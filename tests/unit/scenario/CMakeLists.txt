add_executable(dofc_scenario_loader_test network_loader_test.cc scenario_loader_test.cc)
target_link_libraries(dofc_scenario_loader_test
                      PRIVATE dofc::scenario GTest::gtest_main GTest::gmock)
target_compile_definitions(dofc_scenario_loader_test
                           PRIVATE DOFC_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
dofc_target_defaults(dofc_scenario_loader_test)
gtest_discover_tests(dofc_scenario_loader_test)
