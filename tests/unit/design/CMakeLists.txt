foreach(name thesis_examples closed_loop low_rank_eigenvalues certificate location gain_synthesis
        sampled_data sampled_certificate sparse_gain)
  add_executable(dofc_design_${name}_test ${name}_test.cc)
  target_link_libraries(dofc_design_${name}_test PRIVATE dofc::scenario GTest::gtest_main
                        GTest::gmock)
  target_compile_definitions(dofc_design_${name}_test PRIVATE
                             DOFC_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
  dofc_target_defaults(dofc_design_${name}_test)
  gtest_discover_tests(dofc_design_${name}_test)
endforeach()
