foreach(subsystem common linkage aero plant sensitivity control design study)
  if(EXISTS "${CMAKE_CURRENT_SOURCE_DIR}/${subsystem}/CMakeLists.txt")
    add_subdirectory(${subsystem})
  endif()
endforeach()
# The list of benchmark binaries, for .ci/run and benchmarks/track.
get_property(primer_benchmarks GLOBAL PROPERTY PRIMER_BENCHMARKS)
string(REPLACE ";" "\n" primer_benchmarks_lines "${primer_benchmarks}")
file(GENERATE OUTPUT "${PROJECT_BINARY_DIR}/benchmarks.txt" CONTENT "${primer_benchmarks_lines}\n")
