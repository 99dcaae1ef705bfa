add_executable(dofc_sim_test delayed_loop_test.cc discrete_plant_test.cc interlock_test.cc
               loop_identification_test.cc newmark_plant_test.cc pass_worker_test.cc
               physical_initial_test.cc)
target_link_libraries(dofc_sim_test PRIVATE dofc::sim GTest::gtest_main GTest::gmock)
dofc_target_defaults(dofc_sim_test)
gtest_discover_tests(dofc_sim_test)
