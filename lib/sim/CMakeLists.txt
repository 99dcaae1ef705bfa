add_library(dofc_sim delayed_loop.cc discrete_plant.cc interlock.cc loop_identification.cc newmark_plant.cc
            pass_worker.cc plant_state_space.cc pole_identification.cc)
add_library(dofc::sim ALIAS dofc_sim)
target_include_directories(dofc_sim PUBLIC ${PROJECT_SOURCE_DIR}/lib)
target_link_libraries(dofc_sim PUBLIC dofc::modal PRIVATE ${CHOLMOD_LIBRARY} ${SUITESPARSECONFIG_LIBRARY}
                      Threads::Threads)
dofc_target_defaults(dofc_sim)
# The Jacobi path's loops (newmark_plant.cc) are written to be vectorised, which GCC does at -O3;
# -fopenmp-simd lets its `omp simd` reductions (the Newton criterion's sums) vectorise too (no OpenMP
# runtime); -ffp-contract=off keeps its target_clones' arithmetic the same (no FMA in one of them).
# Never batched into a unity source (DOFC_BUILD_PROFILE main), which would drop these options.
set_source_files_properties(
  newmark_plant.cc PROPERTIES COMPILE_OPTIONS "-O3;-fopenmp-simd;-ffp-contract=off"
                              SKIP_UNITY_BUILD_INCLUSION ON)
