# One folder per node; the `dofc` binary dispatches subcommands to them.
add_subdirectory(design)
add_subdirectory(testbed)
add_subdirectory(recorder)  # dofc record, dofc bag; also adds recorder_launch.cc to dofc_testbed
add_subdirectory(plot)      # dofc plot FILE.mcap
add_subdirectory(security)  # dofc security init
add_subdirectory(dofc)
