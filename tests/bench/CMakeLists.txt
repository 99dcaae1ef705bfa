# Benchmark programs (issue 8). Built with the tree so that `tests/bench/run` and the smoke test
# find them in the build directory; none of them is a test. The one CTest test here,
# bench.smoke, runs the whole suite in a tiny configuration and checks only that it still
# produces a well-formed table (no timing assertions).
function(dofc_bench name)
  add_executable(${name} ${ARGN})
  target_include_directories(${name} PRIVATE ${PROJECT_SOURCE_DIR}/lib)
  dofc_target_defaults(${name})
endfunction()

# Line 1: one hop on dofc/measurement, ping/pong between two processes.
dofc_bench(dofc_hop_bench hop_bench.cc)
target_link_libraries(dofc_hop_bench PRIVATE dofc::transport fmt::fmt CLI11::CLI11)
# Line 3: plant step cost vs N (modal propagator, sparse Newmark) and a STREAM triad.
dofc_bench(dofc_plant_step_bench plant_step_bench.cc)
target_link_libraries(dofc_plant_step_bench PRIVATE dofc::sim fmt::fmt CLI11::CLI11)
# Line 5: `dofc record` rate over loopback and the MCAP writer against dd.
dofc_bench(dofc_record_bench record_bench.cc)
target_link_libraries(dofc_record_bench PRIVATE dofc::record dofc::transport fmt::fmt
                      nlohmann_json::nlohmann_json)
# Fault-injection overhead (issue 4).
dofc_bench(dofc_injection_bench injection_bench.cc)
target_link_libraries(dofc_injection_bench PRIVATE dofc::transport fmt::fmt)

find_package(Python3 COMPONENTS Interpreter)
if(Python3_Interpreter_FOUND)
  add_test(NAME bench.smoke
           COMMAND ${Python3_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/suite.py --smoke
                   --build-dir ${PROJECT_BINARY_DIR} --check)
  set_tests_properties(bench.smoke PROPERTIES LABELS "bench" TIMEOUT 120 RUN_SERIAL FALSE)
endif()
# The testbed's report step on a 100,000-step run with 1 s of loop delay (issue 13).
dofc_bench(dofc_report_bench report_bench.cc)
target_link_libraries(dofc_report_bench PRIVATE dofc::testbed fmt::fmt CLI11::CLI11
                      nlohmann_json::nlohmann_json)
