# dofc plot: the report's figures from any recording (reads it through dofc bag export).
add_library(dofc_plot plot_command.cc)
add_library(dofc::plot ALIAS dofc_plot)
target_include_directories(dofc_plot PUBLIC ${PROJECT_SOURCE_DIR}/nodes)
target_link_libraries(dofc_plot PUBLIC dofc::recorder dofc::report dofc::model CLI11::CLI11
                      PRIVATE fmt::fmt)
dofc_target_defaults(dofc_plot)
