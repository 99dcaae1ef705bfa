# MCAP conformance (tests/js/conformance.js): a corpus written by the reference TypeScript
# library (@mcap/core, pinned in package-lock.json; `npm ci` here, deploy/install-deps does it)
# over the spec's optional features, read by its stream reader and by `dofc bag info --json` /
# `dofc bag export --json`, which must agree on every file. 141 files; about 30 s
# on the loaded 2-core machine. Found: @mcap/core 2.2.2 writes wrong Metadata Index offsets for
# unchunked files (dofc then reads the metadata from the data section).
# DOFC_NODE_EXECUTABLE comes from tests/integration/recording.cmake.
if(DOFC_NODE_EXECUTABLE)
  add_test(NAME js.mcap_conformance
           COMMAND ${DOFC_NODE_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/conformance.js
                   --dofc $<TARGET_FILE:dofc> --out ${CMAKE_CURRENT_BINARY_DIR}/conformance)
else()
  # A failure, not a skip: CI must have Node.js.
  add_test(NAME js.mcap_conformance
           COMMAND sh -c "echo 'node (Node.js) was not found at configure time; deploy/install-deps installs it' >&2; exit 1")
endif()
set_tests_properties(js.mcap_conformance PROPERTIES TIMEOUT 300)
