add_executable(dofc_testbed_run_model_test run_model_test.cc)
target_link_libraries(dofc_testbed_run_model_test PRIVATE dofc::testbed GTest::gtest_main GTest::gmock)
dofc_target_defaults(dofc_testbed_run_model_test)
gtest_discover_tests(dofc_testbed_run_model_test)
# Node logic without DDS: the pairs' gain-epoch check, the plant's command collection, the
# pair's control step, the live status line, the nodes' summaries (plant.json, sa-<i>.json).
add_executable(dofc_testbed_unit_test gain_epoch_validator_test.cc command_collector_test.cc
                                      pair_controller_test.cc progress_test.cc listen_to_test.cc
                                      node_summaries_test.cc live_plant_test.cc step_schedule_test.cc
                                      pair_health_test.cc start_gate_test.cc
                                      plant_state_check_test.cc pair_epochs_test.cc
                                      run_reporter_test.cc)
target_link_libraries(dofc_testbed_unit_test PRIVATE dofc::testbed GTest::gtest_main GTest::gmock)
dofc_target_defaults(dofc_testbed_unit_test)
gtest_discover_tests(dofc_testbed_unit_test TEST_PREFIX "testbed_unit." PROPERTIES TIMEOUT 60)
# Issue 20: trajectory.csv streamed (cap, full disk, cut last line) and the report's digest.
add_executable(dofc_trajectory_stream_test trajectory_stream_test.cc)
target_link_libraries(dofc_trajectory_stream_test PRIVATE dofc::testbed GTest::gtest_main
                      GTest::gmock)
dofc_target_defaults(dofc_trajectory_stream_test)
gtest_discover_tests(dofc_trajectory_stream_test TEST_PREFIX "trajectory." PROPERTIES TIMEOUT 60)
