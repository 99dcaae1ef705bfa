# The node runtime: what every testbed process needs around its step logic (stop signals,
# streaming statistics, write accounting). Depends on transport only; never on design.
add_library(dofc_runtime
  data_listener.cc
  latency_histogram.cc
  realtime_priority.cc)
add_library(dofc::runtime ALIAS dofc_runtime)
target_include_directories(dofc_runtime PUBLIC ${PROJECT_SOURCE_DIR}/lib)
target_link_libraries(dofc_runtime PUBLIC dofc::transport nlohmann_json::nlohmann_json fmt::fmt)
dofc_target_defaults(dofc_runtime)
