# One folder per module, each one target dofc::<module>; dependencies point one way:
#   model <- modal <- sim <- design <- scenario; transport depends on none of them
add_subdirectory(model)
add_subdirectory(modal)
add_subdirectory(sim)
add_subdirectory(design)
add_subdirectory(scenario)
add_subdirectory(transport)  # DDS: depends only on the idlc-generated wire types, fmt, ddsc
add_subdirectory(record)     # MCAP files: depends on zstd, lz4, fmt; never on DDS or design
add_subdirectory(report)     # SVG figures and the HTML report: fmt, nlohmann_json only
add_subdirectory(runtime)    # node runtime: stop signals, streaming statistics; on transport only
