add_executable(dofc_security_test security_documents_test.cc)
target_link_libraries(dofc_security_test PRIVATE dofc::security GTest::gtest_main GTest::gmock)
dofc_target_defaults(dofc_security_test)
gtest_discover_tests(dofc_security_test TEST_PREFIX "security." PROPERTIES TIMEOUT 60)
