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
          jet_code.cc mpc_controller.cc mpc_problem.cc plant_predictor.cc roll_rate_pd.cc
          solve_summary.cc sqp_solver.cc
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
primer_inline_hot_path(plant_predictor.cc jet_code.cc)

# The same Jet passes for AVX2 and AVX-512 (control/jet_code.h; cmake/PrimerHelpers.cmake).
# The baseline's alignment (16 bytes, SSE2) for Eigen's fixed-size objects, so that a Jet, a
# workspace or a model has the same layout in both builds (jet_code.h, "Layout").
if(PRIMER_JET_VARIANTS)
  primer_add_isa_variants(primer_control jet SOURCE jet_code_variant.cc
    DEFINE PRIMER_JET_VARIANT HAVE PRIMER_HAVE_JET
    DEPS primer::plant Eigen3::Eigen Ceres::ceres
    DEFINITIONS EIGEN_MAX_ALIGN_BYTES=16 EIGEN_MAX_STATIC_ALIGN_BYTES=16)
endif()
