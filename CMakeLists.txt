cmake_minimum_required(VERSION 3.20)
project(dofc VERSION 0.1.0 LANGUAGES C CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE RelWithDebInfo CACHE STRING "Build type" FORCE)
endif()
if(POLICY CMP0118)
  cmake_policy(SET CMP0118 NEW)
endif()

# What deploy/build configured this directory for: "full" (deploy/test: every target,
# RelWithDebInfo) or "main" (deploy/run: the dofc executable only, -O2 without debug info and
# unity builds, CMAKE_UNITY_BUILD; a source with its own compile options is kept out of the
# batches with SKIP_UNITY_BUILD_INCLUSION). Recorded so that deploy/build --main reuses a full
# build directory instead of reconfiguring it.
set(DOFC_BUILD_PROFILE "full" CACHE STRING "deploy/build profile of this build directory: full or main")
set_property(CACHE DOFC_BUILD_PROFILE PROPERTY STRINGS full main)
set(CMAKE_UNITY_BUILD_BATCH_SIZE 6 CACHE STRING "Sources per unity batch (when CMAKE_UNITY_BUILD)")

option(DOFC_WERROR "Treat warnings as errors" ON)
set(DOFC_WARNINGS -Wall -Wextra -Wpedantic -Wshadow -Wnon-virtual-dtor -Wold-style-cast
    -Wcast-align -Woverloaded-virtual -Wconversion -Wno-sign-conversion)
if(DOFC_WERROR)
  list(APPEND DOFC_WARNINGS -Werror)
endif()

# Third-party packages, all from Debian 12 (deploy/install-deps installs them).
find_package(Eigen3 3.4 REQUIRED NO_MODULE)
find_package(Protobuf REQUIRED)
find_package(fmt REQUIRED)
find_package(Threads REQUIRED)
find_package(CLI11 REQUIRED)
find_package(nlohmann_json 3 REQUIRED)
find_package(GTest REQUIRED)
find_package(CycloneDDS REQUIRED)  # C API (ddsc) and idlc_generate(); see idl/, lib/transport/
find_path(SPECTRA_INCLUDE_DIR Spectra/SymGEigsShiftSolver.h REQUIRED)
find_path(CHOLMOD_INCLUDE_DIR cholmod.h PATH_SUFFIXES suitesparse REQUIRED)
find_library(CHOLMOD_LIBRARY cholmod REQUIRED)
find_library(SUITESPARSECONFIG_LIBRARY suitesparseconfig REQUIRED)
# Dense eigensolvers (lib/modal/dense_lapack.cc): LAPACKE over the system's LAPACK and BLAS, the
# libraries SciPy on the same machine uses (Debian: liblapack.so.3 / libblas.so.3, which
# libopenblas-dev points at OpenBLAS through update-alternatives).
find_path(LAPACKE_INCLUDE_DIR lapacke.h REQUIRED)
find_library(LAPACKE_LIBRARY lapacke REQUIRED)
find_library(LAPACK_LIBRARY lapack REQUIRED)
find_library(BLAS_LIBRARY blas REQUIRED)

# Every project target compiles with the same warnings.
function(dofc_target_defaults target)
  target_compile_options(${target} PRIVATE $<$<COMPILE_LANGUAGE:CXX>:${DOFC_WARNINGS}>)
endfunction()

enable_testing()
include(GoogleTest)

add_subdirectory(idl)
add_subdirectory(lib)
add_subdirectory(nodes)
add_subdirectory(tests)
