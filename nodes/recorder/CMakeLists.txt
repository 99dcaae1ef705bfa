# The recorder node (`dofc record`) and `dofc bag info|play|export|recover`. The DDS side of
# recording lives here (raw CDR takes, QoS, completeness); lib/record knows only MCAP.
file(READ ${PROJECT_SOURCE_DIR}/idl/dofc.idl DOFC_WIRE_IDL)
configure_file(wire_idl.cc.in ${CMAKE_CURRENT_BINARY_DIR}/wire_idl.cc @ONLY)
set_property(DIRECTORY APPEND PROPERTY CMAKE_CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/idl/dofc.idl)

add_library(dofc_recorder
  bag_export.cc
  bag_info.cc
  bag_play.cc
  completeness.cc
  raw_reader.cc
  recorder_commands.cc
  recorder_lifecycle.cc
  recorder_loop.cc
  recorder_node.cc
  recorder_setup.cc
  recording_writer.cc
  topic_codec.cc
  ${CMAKE_CURRENT_BINARY_DIR}/wire_idl.cc)
add_library(dofc::recorder ALIAS dofc_recorder)
# bag_export.cc writes ordered JSON under the name `json` (its own alias), which clashes with the
# plain nlohmann::json of the other sources when a unity build (deploy/build --main) batches them.
set_source_files_properties(bag_export.cc PROPERTIES SKIP_UNITY_BUILD_INCLUSION ON)
target_include_directories(dofc_recorder PUBLIC ${PROJECT_SOURCE_DIR}/nodes)
target_link_libraries(dofc_recorder PUBLIC dofc::record dofc::recording_proto dofc::transport
                      dofc::testbed CLI11::CLI11 nlohmann_json::nlohmann_json fmt::fmt)
dofc_target_defaults(dofc_recorder)

# The launcher (nodes/testbed/launcher.cc) starts a recorder through this one function; it is
# compiled into dofc_testbed so the testbed does not depend on the recorder library.
target_sources(dofc_testbed PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/recorder_launch.cc)
