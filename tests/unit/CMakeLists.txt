add_subdirectory(model)
add_subdirectory(modal)
add_subdirectory(design)
add_subdirectory(scenario)
