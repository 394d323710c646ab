cmake_minimum_required(VERSION 3.22)
project(primer VERSION 0.1.0 DESCRIPTION "Primer placement and gait design for flapping robots"
        LANGUAGES CXX)

include(FeatureSummary)

if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

option(PRIMER_BUILD_TESTS "Build the GoogleTest suite" ${PROJECT_IS_TOP_LEVEL})
option(PRIMER_BUILD_BENCHMARKS "Build the Google Benchmark binaries" ${PROJECT_IS_TOP_LEVEL})
option(PRIMER_CHECK_MALLOC "Let tests forbid Eigen heap allocation in hot functions" ON)
option(PRIMER_NAN_INIT "Initialize Eigen matrices with NaN (debugging)" OFF)
option(PRIMER_WERROR "Treat warnings in our targets as errors" OFF)
option(PRIMER_SANITIZE "Build our targets with AddressSanitizer + UndefinedBehaviorSanitizer" OFF)
option(PRIMER_FUZZ "Build libFuzzer targets for every file loader (needs clang)" OFF)
option(PRIMER_NATIVE "Compile our targets for this machine's CPU (-march=native): faster, not portable" OFF)
# The predictor's Jet passes also for AVX2 and AVX-512, picked at run time (control/jet_code.h):
# GCC on x86-64 only (the build checks the variants' objects with GNU binutils), and not in the
# sanitizer, fuzz or native builds, which test or run one code.
set(primer_jet_variants_default OFF)
if(CMAKE_CXX_COMPILER_ID STREQUAL "GNU" AND CMAKE_SYSTEM_PROCESSOR MATCHES "^(x86_64|AMD64)$"
   AND NOT PRIMER_SANITIZE AND NOT PRIMER_FUZZ AND NOT PRIMER_NATIVE)
  set(primer_jet_variants_default ON)
endif()
option(PRIMER_JET_VARIANTS "Build the predictor's Jet passes for AVX2 and AVX-512 too, chosen at run time" ${primer_jet_variants_default})
# The aerodynamic kernels also for AVX2 and AVX-512, picked at run time (aero/aero_code.h); the
# same conditions as the Jet variants.
option(PRIMER_AERO_VARIANTS "Build the aerodynamic kernels for AVX2 and AVX-512 too, chosen at run time" ${primer_jet_variants_default})
add_feature_info(tests PRIMER_BUILD_TESTS "GoogleTest suite under tests/")
add_feature_info(benchmarks PRIMER_BUILD_BENCHMARKS "Google Benchmark binaries under benchmarks/")
add_feature_info(check_malloc PRIMER_CHECK_MALLOC "EIGEN_RUNTIME_NO_MALLOC in tests")
add_feature_info(nan_init PRIMER_NAN_INIT "EIGEN_INITIALIZE_MATRICES_BY_NAN")
add_feature_info(werror PRIMER_WERROR "-Werror on our targets")
add_feature_info(sanitize PRIMER_SANITIZE "ASan + UBSan on our targets")
add_feature_info(fuzz PRIMER_FUZZ "libFuzzer targets under tests/fuzz")
add_feature_info(native PRIMER_NATIVE "-march=native on every target (binaries run only on this CPU type)")
add_feature_info(jet_variants PRIMER_JET_VARIANTS "AVX2 / AVX-512 predictor Jet passes, dispatched at run time")
add_feature_info(aero_variants PRIMER_AERO_VARIANTS "AVX2 / AVX-512 aerodynamic kernels, dispatched at run time")

find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(Ceres REQUIRED)
find_package(NLopt REQUIRED)
find_package(Boost REQUIRED COMPONENTS program_options)
find_package(yaml-cpp REQUIRED)
find_package(nlohmann_json 3 REQUIRED)
set_package_properties(Eigen3 PROPERTIES TYPE REQUIRED PURPOSE "linear algebra")
set_package_properties(Ceres PROPERTIES TYPE REQUIRED PURPOSE "sparse collocation (with SuiteSparse)")
set_package_properties(NLopt PROPERTIES TYPE REQUIRED PURPOSE "outer design optimizer")
set_package_properties(yaml-cpp PROPERTIES TYPE REQUIRED PURPOSE "mechanism, plant and study files")
set_package_properties(nlohmann_json PROPERTIES TYPE REQUIRED PURPOSE "JSON results and summaries")

if(PRIMER_FUZZ AND NOT CMAKE_CXX_COMPILER_ID MATCHES "Clang")
  message(FATAL_ERROR "PRIMER_FUZZ needs clang for libFuzzer: configure a separate build "
                      "directory with -DCMAKE_CXX_COMPILER=clang++-14 (scripts/ci-fuzz.sh does)")
endif()
if(PRIMER_FUZZ AND NOT PRIMER_BUILD_TESTS)
  message(FATAL_ERROR "PRIMER_FUZZ needs PRIMER_BUILD_TESTS=ON (the targets live in tests/fuzz)")
endif()

list(APPEND CMAKE_MODULE_PATH "${PROJECT_SOURCE_DIR}/cmake")
include(PrimerHelpers)

add_subdirectory(src)
if(PRIMER_BUILD_TESTS OR PRIMER_BUILD_BENCHMARKS)
  include(PrimerMujoco)
endif()

if(PRIMER_BUILD_TESTS)
  find_package(GTest REQUIRED)
  include(GoogleTest)
  enable_testing()
  add_subdirectory(tests)
endif()

if(PRIMER_BUILD_BENCHMARKS)
  find_package(benchmark REQUIRED)
  add_subdirectory(benchmarks)
endif()

feature_summary(WHAT ENABLED_FEATURES DISABLED_FEATURES PACKAGES_FOUND)
