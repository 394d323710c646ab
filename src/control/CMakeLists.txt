# SuiteSparse LDL + AMD factor the SQP's KKT systems (interior_point_qp.cc). Debian's
# libsuitesparse-dev (which Ceres needs anyway) ships them without a CMake package.
find_path(PRIMER_LDL_INCLUDE_DIR ldl.h PATH_SUFFIXES suitesparse REQUIRED)
find_library(PRIMER_LDL_LIBRARY ldl REQUIRED)
find_library(PRIMER_AMD_LIBRARY amd REQUIRED)
find_library(PRIMER_SUITESPARSECONFIG_LIBRARY suitesparseconfig REQUIRED)
add_library(primer_suitesparse_ldl INTERFACE IMPORTED)
target_include_directories(primer_suitesparse_ldl INTERFACE "${PRIMER_LDL_INCLUDE_DIR}")
target_link_libraries(primer_suitesparse_ldl INTERFACE "${PRIMER_LDL_LIBRARY}"
                      "${PRIMER_AMD_LIBRARY}" "${PRIMER_SUITESPARSECONFIG_LIBRARY}")

primer_add_library(control
  SOURCES hermite_simpson.cc interior_point_qp.cc solve_summary.cc sqp_solver.cc
  PUBLIC_DEPS primer::common Eigen3::Eigen
  PRIVATE_DEPS primer_suitesparse_ldl)
