# Seeded input fuzzer: mutated scenarios and Matrix Market files, each run as a real `dofc`
# subprocess under a time and address-space limit (tests/fuzz/input_fuzz_test.cc). One CTest
# test per shard, so `ctest -j` spreads them.
add_executable(dofc_input_fuzz_test input_fuzz_test.cc)
target_link_libraries(dofc_input_fuzz_test PRIVATE GTest::gtest_main GTest::gmock)
target_include_directories(dofc_input_fuzz_test PRIVATE ${PROJECT_SOURCE_DIR}/tests/support)
target_compile_definitions(dofc_input_fuzz_test PRIVATE DOFC_BINARY="$<TARGET_FILE:dofc>"
                           DOFC_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
add_dependencies(dofc_input_fuzz_test dofc)
dofc_target_defaults(dofc_input_fuzz_test)
gtest_discover_tests(dofc_input_fuzz_test TEST_PREFIX "fuzz." PROPERTIES TIMEOUT 300)
