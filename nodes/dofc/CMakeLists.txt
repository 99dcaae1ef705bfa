add_executable(dofc main.cc)
target_link_libraries(dofc PRIVATE dofc::design_command dofc::testbed dofc::recorder dofc::plot CLI11::CLI11)
dofc_target_defaults(dofc)
