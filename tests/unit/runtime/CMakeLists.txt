# The node runtime's pieces: streaming statistics, the reaction and real-time options.
add_executable(dofc_runtime_test latency_histogram_test.cc runtime_options_test.cc)
target_link_libraries(dofc_runtime_test PRIVATE dofc::runtime GTest::gtest_main)
dofc_target_defaults(dofc_runtime_test)
gtest_discover_tests(dofc_runtime_test TEST_PREFIX "runtime." PROPERTIES TIMEOUT 60)
