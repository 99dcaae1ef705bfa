# One folder per module, each one target dofc::<module>; dependencies point one way:
#   model <- modal <- design <- scenario
add_subdirectory(model)
add_subdirectory(modal)
add_subdirectory(design)
add_subdirectory(scenario)
