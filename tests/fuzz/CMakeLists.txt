# Fuzz targets for the input loaders, and ctest replays of their committed inputs.
#
# Adding a loader is one line here plus a <name>_fuzz.cc defining LLVMFuzzerTestOneInput, a
# seed folder corpus/<name>/ and an (empty) regressions/<name>/:
#
#   primer_add_fuzz_target(<name> SOURCES <name>_fuzz.cc DEPS primer::<lib>...
#                          [SEEDS <extra seed folders>...] [DICT dicts/<file>.dict])
#
# Every build (any compiler, Release, ASan) gets fuzz_replay_<name>: replay_main.cc feeding each
# file of regressions/<name>/, corpus/<name>/ and SEEDS to the target, registered as the ctest
# test fuzz_replay.<name>. So a crash input, once committed under regressions/, stays fixed.
# With PRIMER_FUZZ (clang) there is also fuzz_<name>, the libFuzzer binary, and the line
#   <name> <exe> <dict|-> <corpus> <regressions> <seeds>...
# in <build>/fuzz_targets.txt, which scripts/ci-fuzz.sh runs.

if(PRIMER_FUZZ)
  add_custom_target(primer_fuzz)  # builds every fuzz_<name>
endif()
set(primer_fuzz_lines "")

function(primer_add_fuzz_target name)
  cmake_parse_arguments(ARG "" "DICT" "SOURCES;DEPS;SEEDS" ${ARGN})
  set(corpus "${CMAKE_CURRENT_SOURCE_DIR}/corpus/${name}")
  set(regressions "${CMAKE_CURRENT_SOURCE_DIR}/regressions/${name}")
  set(seeds "")
  foreach(dir "${corpus}" "${regressions}" ${ARG_SEEDS})
    if(NOT IS_ABSOLUTE "${dir}")
      set(dir "${PROJECT_SOURCE_DIR}/${dir}")
    endif()
    if(NOT IS_DIRECTORY "${dir}")
      message(FATAL_ERROR "fuzz target ${name}: folder ${dir} is missing")
    endif()
    if(NOT dir STREQUAL corpus AND NOT dir STREQUAL regressions)
      list(APPEND seeds "${dir}")
    endif()
  endforeach()
  set(dict "-")
  if(ARG_DICT)
    set(dict "${CMAKE_CURRENT_SOURCE_DIR}/${ARG_DICT}")
  endif()

  add_executable(fuzz_replay_${name} replay_main.cc ${ARG_SOURCES})
  target_link_libraries(fuzz_replay_${name} PRIVATE ${ARG_DEPS})
  primer_configure_target(fuzz_replay_${name})
  target_compile_definitions(fuzz_replay_${name} PRIVATE PRIMER_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
  # From the source root, as scripts/ci-fuzz.sh runs the fuzzers, so that relative paths in
  # inputs (a plant's `mechanism:`) resolve the same way in both.
  add_test(NAME fuzz_replay.${name}
           COMMAND fuzz_replay_${name} "${regressions}" "${corpus}" ${seeds}
           WORKING_DIRECTORY "${PROJECT_SOURCE_DIR}")
  set_tests_properties(fuzz_replay.${name} PROPERTIES TIMEOUT 300)

  if(PRIMER_FUZZ)
    add_executable(fuzz_${name} ${ARG_SOURCES})
    target_link_libraries(fuzz_${name} PRIVATE ${ARG_DEPS})
    primer_configure_target(fuzz_${name})
    target_compile_definitions(fuzz_${name} PRIVATE PRIMER_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
    target_link_options(fuzz_${name} PRIVATE -fsanitize=fuzzer)
    add_dependencies(primer_fuzz fuzz_${name})
    list(JOIN seeds " " seeds_text)
    set(primer_fuzz_lines
        "${primer_fuzz_lines}${name} $<TARGET_FILE:fuzz_${name}> ${dict} ${corpus} ${regressions} ${seeds_text}\n"
        PARENT_SCOPE)
  endif()
endfunction()

# One line per loader.
primer_add_fuzz_target(mechanism SOURCES mechanism_fuzz.cc DEPS primer::linkage
                       SEEDS studies/mechanisms DICT dicts/mechanism.dict)
primer_add_fuzz_target(override SOURCES override_fuzz.cc DEPS primer::linkage
                       DICT dicts/override.dict)
primer_add_fuzz_target(expression SOURCES expression_fuzz.cc DEPS primer::linkage
                       DICT dicts/expression.dict)
primer_add_fuzz_target(plant SOURCES plant_fuzz.cc DEPS primer::plant
                       SEEDS studies/plants DICT dicts/plant.dict)
primer_add_fuzz_target(study SOURCES study_fuzz.cc DEPS primer::study DICT dicts/study.dict)
# Not a loader: the output layer (common/output.h) on real paths in a private scratch folder.
primer_add_fuzz_target(output SOURCES output_fuzz.cc DEPS primer::common)

if(PRIMER_FUZZ)
  file(GENERATE OUTPUT "${PROJECT_BINARY_DIR}/fuzz_targets.txt" CONTENT "${primer_fuzz_lines}")
endif()

# A replay that finds no inputs must fail (a moved corpus would otherwise pass silently).
file(MAKE_DIRECTORY "${CMAKE_CURRENT_BINARY_DIR}/empty_replay_folder")
add_test(NAME fuzz_replay.no_inputs_is_a_failure
         COMMAND fuzz_replay_expression "${CMAKE_CURRENT_BINARY_DIR}/empty_replay_folder")
set_tests_properties(fuzz_replay.no_inputs_is_a_failure PROPERTIES
  PASS_REGULAR_EXPRESSION "fuzz replay: no inputs found" WILL_FAIL FALSE)
