# Multi-process testbed runs: real `dofc` processes on DDS, each test in its own temporary
# directory; the launcher picks a unique domain and partition per run.
function(dofc_integration_test name prefix timeout)
  add_executable(${name} ${ARGN})
  target_link_libraries(${name} PRIVATE GTest::gtest_main GTest::gmock
                        nlohmann_json::nlohmann_json)
  target_include_directories(${name} PRIVATE ${PROJECT_SOURCE_DIR}/tests/support
                             ${PROJECT_SOURCE_DIR}/nodes)
  target_compile_definitions(${name} PRIVATE DOFC_BINARY="$<TARGET_FILE:dofc>"
                             DOFC_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
  add_dependencies(${name} dofc)
  dofc_target_defaults(${name})
  gtest_discover_tests(${name} TEST_PREFIX "${prefix}." PROPERTIES TIMEOUT ${timeout}
                       DISCOVERY_TIMEOUT 60)
endfunction()

dofc_integration_test(dofc_testbed_test testbed 300 testbed_test.cc)
target_link_libraries(dofc_testbed_test PRIVATE dofc::sim)
# Communication graphs on the testbed: subscriptions per graph, messages per edge.
dofc_integration_test(dofc_communication_test communication 400 communication_test.cc)
# Fault injection, delay margin, degraded mode.
dofc_integration_test(dofc_network_test network 600 network_test.cc)
# report.html in headless Chromium, the live status line.
dofc_integration_test(dofc_report_test report 400 report_test.cc)
target_compile_definitions(dofc_report_test PRIVATE
                           DOFC_ARTEFACT_DIR="${PROJECT_BINARY_DIR}/test-artefacts")
# DDS Security: security init, intruders without certificates, access control, capture.
add_executable(dofc_intruder intruder_main.cc)
target_link_libraries(dofc_intruder PRIVATE dofc::transport)
dofc_target_defaults(dofc_intruder)
dofc_integration_test(dofc_secure_test secure 600 secure_test.cc)
target_compile_definitions(dofc_secure_test PRIVATE DOFC_INTRUDER="$<TARGET_FILE:dofc_intruder>")
add_dependencies(dofc_secure_test dofc_intruder)
target_link_libraries(dofc_secure_test PRIVATE dofc::transport)  # StationPartition
# Multi-host over Linux network namespaces (root), link cuts.
dofc_integration_test(dofc_netns_test netns 600 netns_test.cc)
# deploy/systemd's units bring up a real (loopback, secure) deployment.
dofc_integration_test(dofc_deploy_test deploy 300 deploy_test.cc)
# Verdicts: refusal of unstable sampled loops, the plant interlock, null measurements, SIGTERM.
dofc_integration_test(dofc_verdict_test verdict 300 verdict_test.cc)
target_link_libraries(dofc_verdict_test PRIVATE fmt::fmt)
# Issue 14: a hostile participant on a plain run, one sample per row of the issue's table;
# every refusal counted by reason, the lockstep loop bit-identical to the offline one.
dofc_integration_test(dofc_hostile_test hostile 300 hostile_test.cc)
target_compile_definitions(dofc_hostile_test PRIVATE DOFC_INTRUDER="$<TARGET_FILE:dofc_intruder>")
add_dependencies(dofc_hostile_test dofc_intruder)
# Issue 18: report.html and sweep.html from worst-case data, rendered by headless Chromium:
# no text leaves its figure or overlaps another, every series drawn, overflow bins labelled.
add_executable(dofc_figures_test figures_test.cc)
target_link_libraries(dofc_figures_test PRIVATE dofc::report dofc::testbed GTest::gtest_main
                      GTest::gmock nlohmann_json::nlohmann_json fmt::fmt)
target_include_directories(dofc_figures_test PRIVATE ${PROJECT_SOURCE_DIR}/tests/support
                           ${PROJECT_SOURCE_DIR}/nodes)
target_compile_definitions(dofc_figures_test PRIVATE
                           DOFC_ARTEFACT_DIR="${PROJECT_BINARY_DIR}/test-artefacts"
                           DOFC_BINARY="$<TARGET_FILE:dofc>" DOFC_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
dofc_target_defaults(dofc_figures_test)
gtest_discover_tests(dofc_figures_test TEST_PREFIX "figures." PROPERTIES TIMEOUT 300)
# Issue 20: runs of hours on short real runs: node RSS flat (N vs 4N steps), `dofc report DIR`
# after the launcher was SIGKILLed, a file-size limit (full disk) stopping the run cleanly.
dofc_integration_test(dofc_long_run_test long_run 300 long_run_test.cc)
