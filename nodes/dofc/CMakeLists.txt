add_executable(dofc main.cc)
target_link_libraries(dofc PRIVATE dofc::design_command dofc::testbed dofc::recorder dofc::plot dofc::security
                      CLI11::CLI11)
dofc_target_defaults(dofc)
