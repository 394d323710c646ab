# One library per subsystem, in dependency order: a folder uses only those above it.
foreach(subsystem common linkage aero plant sensitivity control design study report cli)
  if(EXISTS "${CMAKE_CURRENT_SOURCE_DIR}/${subsystem}/CMakeLists.txt")
    add_subdirectory(${subsystem})
  endif()
endforeach()
