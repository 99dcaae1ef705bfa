# The recorder's DDS-free parts: completeness accounting, the injected-count reader, the file
# side (chunks closed by age), the CDR decoding of recorded payloads.
add_executable(dofc_recorder_test completeness_test.cc recording_writer_test.cc topic_codec_test.cc
                                  recorder_lifecycle_test.cc recorder_setup_test.cc)
target_link_libraries(dofc_recorder_test PRIVATE dofc::recorder GTest::gtest_main GTest::gmock)
dofc_target_defaults(dofc_recorder_test)
gtest_discover_tests(dofc_recorder_test TEST_PREFIX "recorder." PROPERTIES TIMEOUT 60)
