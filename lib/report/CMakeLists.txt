# Figures and the HTML report: inline SVG written by the project (no plotting service, no
# network fetches). Depends on fmt and nlohmann_json only.
add_library(dofc_report html_report.cc svg_plot.cc)
add_library(dofc::report ALIAS dofc_report)
target_include_directories(dofc_report PUBLIC ${PROJECT_SOURCE_DIR}/lib)
target_link_libraries(dofc_report PUBLIC nlohmann_json::nlohmann_json PRIVATE fmt::fmt)
dofc_target_defaults(dofc_report)
