add_library(dofc_design
  certificate.cc
  closed_loop.cc
  communication_graph.cc
  design_report.cc
  designer.cc
  gain_synthesis.cc
  location.cc
  low_rank_eigenvalues.cc
  low_rank_eigenvectors.cc
  sampled_certificate.cc
  sampled_data.cc
  sparse_gain.cc)
add_library(dofc::design ALIAS dofc_design)
target_include_directories(dofc_design PUBLIC ${PROJECT_SOURCE_DIR}/lib)
target_link_libraries(dofc_design PUBLIC dofc::sim nlohmann_json::nlohmann_json)
dofc_target_defaults(dofc_design)
