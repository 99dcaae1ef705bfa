# MCAP writer/reader in memory (Sink/Source), plus one file round trip; the spec's optional
# summary, padding and unknown records; allocation limits; salvage by recover. No DDS.
add_executable(dofc_record_test mcap_test.cc mcap_damage_test.cc mcap_spec_test.cc
                                mcap_recover_test.cc)
target_link_libraries(dofc_record_test PRIVATE dofc::record GTest::gtest_main GTest::gmock)
dofc_target_defaults(dofc_record_test)
gtest_discover_tests(dofc_record_test TEST_PREFIX "record." PROPERTIES TIMEOUT 60)
