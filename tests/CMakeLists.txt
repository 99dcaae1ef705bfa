add_subdirectory(unit)
add_subdirectory(cli)
add_subdirectory(fuzz)
add_subdirectory(integration)
include(integration/recording.cmake)  # the recorder: testbed recordings, Node.js reader, replay
add_subdirectory(js)  # MCAP conformance against the reference TypeScript library
add_subdirectory(bench)
