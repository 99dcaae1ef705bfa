# DDS transport: participant, topics and QoS, typed readers/writers, waitset, clocks.
# Depends only on the idlc-generated wire types (idl/dofc.idl), fmt and Cyclone's ddsc; never on
# design/scenario. The only target that links dofc_wire, PRIVATE, so the generated dofc.c is
# compiled once, here, as C (our C++ warnings do not apply to it).
add_library(dofc_transport
  clock.cc
  command_validator.cc
  endpoint.cc
  fault_injector.cc
  fault_plan.cc
  measurement_validator.cc
  participant.cc
  participant_census.cc
  qos.cc
  refusal_log.cc
  refusal_reason.cc
  run_key.cc
  run_membership.cc
  sensor_validator.cc
  status_validator.cc
  topics.cc
  transport_error.cc
  security_files.cc
  station_authority.cc
  transport_options.cc
  wait_set.cc)
add_library(dofc::transport ALIAS dofc_transport)
target_include_directories(dofc_transport PUBLIC
  ${PROJECT_SOURCE_DIR}/lib
  $<TARGET_PROPERTY:dofc_wire,INTERFACE_INCLUDE_DIRECTORIES>)  # "dofc.h"
target_link_libraries(dofc_transport
  PUBLIC CycloneDDS::ddsc nlohmann_json::nlohmann_json fmt::fmt
  PRIVATE dofc_wire)
dofc_target_defaults(dofc_transport)
