# Wire and file schemas. Protobuf: scenario (text format). DDS types (*.idl via idlc) join here.
add_library(dofc_proto STATIC scenario.proto)
add_library(dofc::proto ALIAS dofc_proto)
protobuf_generate(TARGET dofc_proto LANGUAGE cpp)
target_include_directories(dofc_proto PUBLIC ${CMAKE_CURRENT_BINARY_DIR})
target_link_libraries(dofc_proto PUBLIC protobuf::libprotobuf)

# DDS wire types (Cyclone idlc, C binding). The generated dofc.c/dofc.h land in this binary dir;
# `dofc_wire` is an INTERFACE target carrying the .c as an interface source, so only
# dofc::transport links it (PRIVATE: the .c compiles once, there) and re-exports the header dir.
idlc_generate(TARGET dofc_wire FILES dofc.idl)

# Recording encodings (protobuf mirror of dofc.idl), for the recorder and `dofc bag`; the IDL
# text itself is embedded too, as the `omgidl` schema of `--encoding cdr` recordings.
add_library(dofc_recording_proto STATIC recording.proto)
add_library(dofc::recording_proto ALIAS dofc_recording_proto)
protobuf_generate(TARGET dofc_recording_proto LANGUAGE cpp)
target_include_directories(dofc_recording_proto PUBLIC ${CMAKE_CURRENT_BINARY_DIR})
target_link_libraries(dofc_recording_proto PUBLIC protobuf::libprotobuf)
