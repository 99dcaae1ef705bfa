# Included from tests/CMakeLists.txt (paths relative to tests/), so the recording tests can live
# beside the other integration tests without sharing their CMakeLists.txt.
# Recordings (nodes/recorder): a testbed run recorded and read back by the MCAP TypeScript
# library under Node.js (tests/js, packages from `npm ci`), SIGKILL + recover, replay, bad input.
find_program(DOFC_NODE_EXECUTABLE node)
if(NOT DOFC_NODE_EXECUTABLE)
  set(DOFC_NODE_EXECUTABLE "")  # the tests then fail and say so; deploy/install-deps installs it
endif()
add_executable(dofc_recording_test integration/recording_test.cc
                                   integration/recording_crash_test.cc
                                   integration/recording_damage_cli_test.cc
                                   integration/recording_replay_test.cc
                                   integration/recording_limits_test.cc
                                   integration/recording_failed_status_test.cc)
target_link_libraries(dofc_recording_test PRIVATE GTest::gtest_main GTest::gmock
                      nlohmann_json::nlohmann_json dofc::record)
target_include_directories(dofc_recording_test PRIVATE ${PROJECT_SOURCE_DIR}/tests/support)
target_compile_definitions(dofc_recording_test PRIVATE DOFC_BINARY="$<TARGET_FILE:dofc>"
                           DOFC_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
                           DOFC_NODE="${DOFC_NODE_EXECUTABLE}")
add_dependencies(dofc_recording_test dofc)
dofc_target_defaults(dofc_recording_test)
gtest_discover_tests(dofc_recording_test TEST_PREFIX "recording." PROPERTIES TIMEOUT 400
                     DISCOVERY_TIMEOUT 60)
