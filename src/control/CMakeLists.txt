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
  SOURCES active_set_qp.cc bank_reference.cc ceres_reference.cc closed_loop_flight.cc
          closed_loop_metrics.cc hermite_simpson.cc interior_point_qp.cc ipopt_solver.cc
          mpc_controller.cc mpc_problem.cc plant_predictor.cc roll_rate_pd.cc solve_summary.cc
          sqp_solver.cc
  PUBLIC_DEPS primer::common primer::plant Eigen3::Eigen
  PRIVATE_DEPS primer_suitesparse_ldl Ceres::ceres)

# The IPOPT peer (ipopt_solver.cc) is compiled in when pkg-config finds ipopt.
find_package(PkgConfig QUIET)
if(PkgConfig_FOUND)
  pkg_check_modules(IPOPT QUIET IMPORTED_TARGET ipopt)
endif()
add_feature_info(ipopt IPOPT_FOUND "IPOPT peer of the MPC solver (coinor-libipopt-dev, pkg-config ipopt)")
if(IPOPT_FOUND)
  target_link_libraries(primer_control PRIVATE PkgConfig::IPOPT)
  target_compile_definitions(primer_control PRIVATE PRIMER_HAVE_IPOPT)
endif()
# The predictor's Jet Jacobian of the plant (cmake/PrimerHelpers.cmake).
primer_inline_hot_path(plant_predictor.cc)
