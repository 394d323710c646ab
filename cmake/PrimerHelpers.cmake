# Helpers shared by every primer target: warnings, language level, sanitizers.

# primer_configure_target(<target>): settings every one of our targets gets.
function(primer_configure_target target)
  target_compile_features(${target} PUBLIC cxx_std_20)
  target_compile_options(${target} PRIVATE -Wall -Wextra -Wpedantic)
  if(PRIMER_WERROR)
    target_compile_options(${target} PRIVATE -Werror)
  endif()
  if(PRIMER_NAN_INIT)
    target_compile_definitions(${target} PUBLIC EIGEN_INITIALIZE_MATRICES_BY_NAN)
  endif()
  # Sanitizers: every report is fatal (-fno-sanitize-recover), so a test or fuzz input that
  # triggers one fails. _GLIBCXX_ASSERTIONS adds libstdc++ bounds checks (operator[] etc.),
  # which catch reads past size() that stay inside a vector's capacity, where ASan is blind.
  if(PRIMER_SANITIZE OR PRIMER_FUZZ)
    target_compile_options(${target} PUBLIC -fsanitize=address,undefined
                           -fno-sanitize-recover=all -fno-omit-frame-pointer)
    target_compile_definitions(${target} PUBLIC _GLIBCXX_ASSERTIONS)
    target_link_options(${target} PUBLIC -fsanitize=address,undefined)
  endif()
  # Fuzzing: coverage instrumentation on every target; only the fuzz executables themselves
  # link libFuzzer's main (-fsanitize=fuzzer, tests/fuzz/CMakeLists.txt).
  if(PRIMER_FUZZ)
    target_compile_options(${target} PUBLIC -fsanitize=fuzzer-no-link)
  endif()
endfunction()

# primer_add_library(<name> SOURCES ... [PUBLIC_DEPS ...] [PRIVATE_DEPS ...])
# Builds primer_<name> with alias primer::<name>. Headers include as "<name>/file.h".
function(primer_add_library name)
  cmake_parse_arguments(ARG "" "" "SOURCES;PUBLIC_DEPS;PRIVATE_DEPS" ${ARGN})
  add_library(primer_${name} ${ARG_SOURCES})
  add_library(primer::${name} ALIAS primer_${name})
  target_include_directories(primer_${name} PUBLIC "${PROJECT_SOURCE_DIR}/src")
  target_link_libraries(primer_${name} PUBLIC ${ARG_PUBLIC_DEPS} PRIVATE ${ARG_PRIVATE_DEPS})
  primer_configure_target(primer_${name})
endfunction()

# primer_add_test(<name> SOURCES ... DEPS ...): one GoogleTest binary, tests discovered by ctest.
function(primer_add_test name)
  cmake_parse_arguments(ARG "" "" "SOURCES;DEPS" ${ARGN})
  add_executable(${name} ${ARG_SOURCES})
  target_link_libraries(${name} PRIVATE ${ARG_DEPS} primer::test_support GTest::gtest_main)
  primer_configure_target(${name})
  if(PRIMER_CHECK_MALLOC)
    target_compile_definitions(${name} PRIVATE EIGEN_RUNTIME_NO_MALLOC PRIMER_CHECK_MALLOC)
  endif()
  target_compile_definitions(${name} PRIVATE
    PRIMER_SOURCE_DIR="${PROJECT_SOURCE_DIR}" PRIMER_BINARY_DIR="${PROJECT_BINARY_DIR}")
  gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60
                       PROPERTIES ENVIRONMENT "PRIMER_DATA_DIR=${PROJECT_SOURCE_DIR}/studies")
endfunction()

# primer_add_benchmark(<name> SOURCES ... DEPS ...): one Google Benchmark binary.
function(primer_add_benchmark name)
  cmake_parse_arguments(ARG "" "" "SOURCES;DEPS" ${ARGN})
  add_executable(${name} ${ARG_SOURCES})
  target_link_libraries(${name} PRIVATE ${ARG_DEPS} benchmark::benchmark)
  primer_configure_target(${name})
  target_compile_definitions(${name} PRIVATE PRIMER_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
  set_property(GLOBAL APPEND PROPERTY PRIMER_BENCHMARKS ${name})
endfunction()
