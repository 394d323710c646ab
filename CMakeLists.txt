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
add_feature_info(tests PRIMER_BUILD_TESTS "GoogleTest suite under tests/")
add_feature_info(benchmarks PRIMER_BUILD_BENCHMARKS "Google Benchmark binaries under benchmarks/")
add_feature_info(check_malloc PRIMER_CHECK_MALLOC "EIGEN_RUNTIME_NO_MALLOC in tests")
add_feature_info(nan_init PRIMER_NAN_INIT "EIGEN_INITIALIZE_MATRICES_BY_NAN")
add_feature_info(werror PRIMER_WERROR "-Werror on our targets")
add_feature_info(sanitize PRIMER_SANITIZE "ASan + UBSan on our targets")
add_feature_info(fuzz PRIMER_FUZZ "libFuzzer targets under tests/fuzz")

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
