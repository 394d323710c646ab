add_subdirectory(support)
foreach(subsystem common linkage aero plant sensitivity control design study report cli)
  if(EXISTS "${CMAKE_CURRENT_SOURCE_DIR}/${subsystem}/CMakeLists.txt")
    add_subdirectory(${subsystem})
  endif()
endforeach()
# Fuzz targets (PRIMER_FUZZ, clang) and, in every build, the replay of their committed seeds and
# crash inputs as ordinary tests.
add_subdirectory(fuzz)
