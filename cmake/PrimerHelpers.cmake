# Helpers shared by every primer target: warnings, language level, sanitizers.

# primer_configure_target(<target>): settings every one of our targets gets.
function(primer_configure_target target)
  target_compile_features(${target} PUBLIC cxx_std_20)
  target_compile_options(${target} PRIVATE -Wall -Wextra -Wpedantic)
  if(PRIMER_WERROR)
    target_compile_options(${target} PRIVATE -Werror)
  endif()
  # Native code (AVX2/FMA where the CPU has them) on every one of our targets alike: PUBLIC, so
  # each translation unit that instantiates Eigen's inline code sees the same ISA (mixing ISA
  # flags across units that share inline Eigen functions would break the one-definition rule).
  # FMA contraction rounds differently in the last bits; the linkage and plant tests pass
  # unchanged in such a build.
  if(PRIMER_NATIVE)
    target_compile_options(${target} PUBLIC -march=native)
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

# primer_inline_hot_path(<source>...): sources (of the calling directory) that instantiate the
# plant's right-hand side, EvaluateDynamics (plant/plant_dynamics.h), for Ceres Jets or doubles
# on a hot path. GCC's default inlining limits leave each fixed-size Eigen expression of a Jet
# operation (ceres::Jet<double, 24>: one 24-wide vector expression per +, *) as an out-of-line
# call; raising them inlines those kernels into the right-hand side. Measured (callgrind,
# BM_PredictorJacobian, GCC 12 -O3): 898k -> 593k instructions, 102 -> 68 us. Semantics and
# rounding are unchanged (no new ISA, no fast-math); clang keeps its own heuristics.
function(primer_inline_hot_path)
  if(CMAKE_CXX_COMPILER_ID STREQUAL "GNU")
    set_source_files_properties(${ARGN} PROPERTIES COMPILE_OPTIONS
      "--param=max-inline-insns-single=2000;--param=max-inline-insns-auto=400;--param=large-function-growth=2000;--param=inline-unit-growth=2000")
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

# primer_add_test(<name> SOURCES ... DEPS ... [LABELS ...]): one GoogleTest binary, tests
# discovered by ctest. LABELS go on every discovered test (e.g. "slow": the ASan stage skips it).
function(primer_add_test name)
  cmake_parse_arguments(ARG "" "" "SOURCES;DEPS;LABELS" ${ARGN})
  add_executable(${name} ${ARG_SOURCES})
  target_link_libraries(${name} PRIVATE ${ARG_DEPS} primer::test_support GTest::gtest_main)
  primer_configure_target(${name})
  if(PRIMER_CHECK_MALLOC)
    target_compile_definitions(${name} PRIVATE EIGEN_RUNTIME_NO_MALLOC PRIMER_CHECK_MALLOC)
  endif()
  target_compile_definitions(${name} PRIVATE
    PRIMER_SOURCE_DIR="${PROJECT_SOURCE_DIR}" PRIMER_BINARY_DIR="${PROJECT_BINARY_DIR}")
  set(labels "")
  if(ARG_LABELS)
    set(labels LABELS "${ARG_LABELS}")
  endif()
  gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60
                       PROPERTIES ENVIRONMENT "PRIMER_DATA_DIR=${PROJECT_SOURCE_DIR}/studies"
                       ${labels})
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

# primer_embed_builtins(<output.cc> <namespace> <getter> NAME FILE [NAME FILE ...])
# Generates <output.cc> defining `std::span<const primer::BuiltinFile> <namespace>::<getter>()`
# with the text of each FILE (relative to the source root) under NAME (common/builtin_files.h).
# Re-run when a file changes; the output is rewritten only when its content changes.
function(primer_embed_builtins output namespace getter)
  set(args ${ARGN})
  set(entries "")
  while(args)
    list(POP_FRONT args name file)
    set(path "${PROJECT_SOURCE_DIR}/${file}")
    file(READ "${path}" text)
    string(FIND "${text}" ")primer_yaml\"" clash)
    if(NOT clash EQUAL -1)
      message(FATAL_ERROR "${file} contains the raw-string delimiter )primer_yaml\"")
    endif()
    string(APPEND entries "    {\"${name}\", \"${name} (built-in ${file})\",\n"
                          "     R\"primer_yaml(${text})primer_yaml\"},\n")
    set_property(DIRECTORY APPEND PROPERTY CMAKE_CONFIGURE_DEPENDS "${path}")
  endwhile()
  # string(CONCAT) of quoted pieces: a list would eat the semicolons of the C++ text.
  string(CONCAT content
         "// Generated by primer_embed_builtins (cmake/PrimerHelpers.cmake). Do not edit.\n"
         "#include \"common/builtin_files.h\"\n\nnamespace ${namespace} {\n"
         "std::span<const ::primer::BuiltinFile> ${getter}() {\n"
         "  static constexpr ::primer::BuiltinFile kFiles[] = {\n" "${entries}" "  };\n"
         "  return kFiles;\n}\n}  // namespace ${namespace}\n")
  set(old "")
  if(EXISTS "${output}")
    file(READ "${output}" old)
  endif()
  if(NOT old STREQUAL content)
    file(WRITE "${output}" "${content}")
  endif()
endfunction()

# primer_add_variant_object(<owner> <object library> <variant>): after building the object
# library (one variant of some source compiled for another instruction set), checks its objects
# with cmake/CheckVariantObject.cmake (no symbol the linker could merge with the baseline's, no
# vector register in the static initializer, no FMA), then links them into <owner>, which
# depends on the check.
function(primer_add_variant_object owner objects variant)
  set(stamp "${CMAKE_CURRENT_BINARY_DIR}/${objects}.checked")
  add_custom_command(
    OUTPUT "${stamp}"
    COMMAND "${CMAKE_COMMAND}" "-DOBJECTS=$<TARGET_OBJECTS:${objects}>"
            "-DNM=${CMAKE_NM}" "-DOBJDUMP=${CMAKE_OBJDUMP}" "-DSTAMP=${stamp}"
            -P "${PROJECT_SOURCE_DIR}/cmake/CheckVariantObject.cmake"
    DEPENDS ${objects} $<TARGET_OBJECTS:${objects}>
            "${PROJECT_SOURCE_DIR}/cmake/CheckVariantObject.cmake"
    COMMENT "Checking the ${variant} variant ${objects} for mergeable symbols"
    VERBATIM COMMAND_EXPAND_LISTS)
  add_custom_target(${objects}_check DEPENDS "${stamp}")
  target_sources(${owner} PRIVATE $<TARGET_OBJECTS:${objects}>)
  add_dependencies(${owner} ${objects}_check)
endfunction()

# primer_add_isa_variants(<owner> <name> SOURCE <file> DEFINE <macro> HAVE <prefix>
#                         [DEPS ...] [DEFINITIONS ...] [OPTIONS ...])
# The same source compiled again for AVX2 and for AVX-512 next to the baseline build
# (control/jet_code.h, aero/aero_code.h): for each, an object library <owner>_<name>_avx2 /
# _avx512 built from SOURCE with <macro>=Avx2 / Avx512, the ISA flags, -ffp-contract=off (no
# fused multiply-add: the results must round as the baseline's) and the extra DEFINITIONS and
# OPTIONS, linked against DEPS, checked and linked into <owner> (primer_add_variant_object),
# which is compiled with <prefix>_AVX2 / <prefix>_AVX512 defined.
function(primer_add_isa_variants owner name)
  cmake_parse_arguments(ARG "" "SOURCE;DEFINE;HAVE" "DEPS;DEFINITIONS;OPTIONS" ${ARGN})
  foreach(variant Avx2 Avx512)
    string(TOLOWER ${variant} lower)
    string(TOUPPER ${variant} upper)
    set(isa_flags -mavx2)
    if(variant STREQUAL "Avx512")
      # Eigen refuses -mavx512f without -mfma (its bug 1638); -ffp-contract=off keeps GCC
      # from fusing, and CheckVariantObject.cmake fails the build on any FMA instruction.
      set(isa_flags -mavx512f -mfma)
    endif()
    set(objects ${owner}_${name}_${lower})
    add_library(${objects} OBJECT ${ARG_SOURCE})
    primer_configure_target(${objects})
    target_include_directories(${objects} PRIVATE "${PROJECT_SOURCE_DIR}/src")
    target_link_libraries(${objects} PRIVATE ${ARG_DEPS})
    target_compile_definitions(${objects} PRIVATE ${ARG_DEFINE}=${variant} ${ARG_DEFINITIONS})
    target_compile_options(${objects} PRIVATE ${isa_flags} -ffp-contract=off ${ARG_OPTIONS})
    primer_add_variant_object(${owner} ${objects} ${variant})
    target_compile_definitions(${owner} PRIVATE ${ARG_HAVE}_${upper})
  endforeach()
endfunction()
