# The built-in mechanisms are compiled in, so `--mechanism aerobat` works from any directory.
set(primer_aerobat_file "${PROJECT_SOURCE_DIR}/studies/mechanisms/aerobat.yaml")
file(READ "${primer_aerobat_file}" PRIMER_AEROBAT_YAML)
set_property(DIRECTORY APPEND PROPERTY CMAKE_CONFIGURE_DEPENDS "${primer_aerobat_file}")
configure_file(builtin_mechanisms.cc.in "${CMAKE_CURRENT_BINARY_DIR}/builtin_mechanisms.cc" @ONLY)

primer_add_library(linkage
  SOURCES
    expression.cc
    mechanism.cc
    mechanism_io.cc
    linkage.cc
    gait.cc
    "${CMAKE_CURRENT_BINARY_DIR}/builtin_mechanisms.cc"
  PUBLIC_DEPS primer::common Eigen3::Eigen)
