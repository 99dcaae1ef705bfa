add_library(dofc_testbed
  command_collector.cc
  coordinator_node.cc
  crash_schedule.cc
  gain_epoch_validator.cc
  launcher.cc
  link_cut_schedule.cc
  live_plant.cc
  netns_hosts.cc
  node_common.cc
  node_summaries.cc
  pair_controller.cc
  pair_health.cc
  output_estimate.cc
  plant_node.cc
  process_group.cc
  progress.cc
  run_hosts.cc
  report_command.cc
  run_analysis.cc
  run_model.cc
  run_report.cc
  sa_node.cc
  step_schedule.cc
  simulate.cc
  sweep.cc
  testbed_commands.cc
  trajectory_digest.cc
  trajectory_reader.cc
  trajectory_stream.cc)
add_library(dofc::testbed ALIAS dofc_testbed)
target_include_directories(dofc_testbed PUBLIC ${PROJECT_SOURCE_DIR}/nodes)
target_link_libraries(dofc_testbed PUBLIC dofc::scenario dofc::transport dofc::runtime dofc::design_command dofc::report
                      CLI11::CLI11)
dofc_target_defaults(dofc_testbed)
