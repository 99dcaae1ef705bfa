add_library(dofc_modal dense_lapack.cc modal_analysis.cc)
add_library(dofc::modal ALIAS dofc_modal)
target_include_directories(dofc_modal PUBLIC ${PROJECT_SOURCE_DIR}/lib)
target_include_directories(dofc_modal SYSTEM PRIVATE ${SPECTRA_INCLUDE_DIR} ${CHOLMOD_INCLUDE_DIR}
                           ${LAPACKE_INCLUDE_DIR})
target_link_libraries(dofc_modal PUBLIC dofc::model
                      PRIVATE ${CHOLMOD_LIBRARY} ${SUITESPARSECONFIG_LIBRARY} ${LAPACKE_LIBRARY}
                              ${LAPACK_LIBRARY} ${BLAS_LIBRARY})
dofc_target_defaults(dofc_modal)
