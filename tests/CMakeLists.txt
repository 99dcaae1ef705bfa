add_subdirectory(unit)
add_subdirectory(cli)
add_subdirectory(fuzz)
add_subdirectory(integration)
include(integration/recording.cmake)  # the recorder: testbed recordings, Node.js reader, replay
add_subdirectory(js)  # MCAP conformance against the reference TypeScript library
add_subdirectory(bench)
# The main job (deploy/run) builds only `dofc` and what it links; deploy/test builds everything.
add_test(NAME deploy.main_build
         COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/deploy/main_build_test.sh ${PROJECT_SOURCE_DIR})
set_tests_properties(deploy.main_build PROPERTIES TIMEOUT 300)
