add_library(dofc_model
  chain.cc
  input_checks.cc
  matrix_market.cc
  huge_page_heap.cc
  memory_budget.cc
  structure.cc
  structure_validator.cc)
add_library(dofc::model ALIAS dofc_model)
target_include_directories(dofc_model PUBLIC ${PROJECT_SOURCE_DIR}/lib)
target_link_libraries(dofc_model PUBLIC Eigen3::Eigen fmt::fmt)
dofc_target_defaults(dofc_model)
