# Real Cyclone DDS, real processes (fork): each test gets its own domain id and partition on the
# loopback interface, so `ctest -j` runs do not see each other.
add_executable(dofc_transport_test
  config_test.cc
  exchange_test.cc
  fault_injector_test.cc
  liveliness_test.cc
  run_membership_test.cc
  station_authority_test.cc
  validators_test.cc
  wait_set_test.cc)
target_link_libraries(dofc_transport_test PRIVATE dofc::transport fmt::fmt GTest::gtest_main GTest::gmock)
dofc_target_defaults(dofc_transport_test)
# Prefix so `ctest -R transport` selects them (suite names are CamelCase).
gtest_discover_tests(dofc_transport_test TEST_PREFIX "transport." PROPERTIES TIMEOUT 120)
