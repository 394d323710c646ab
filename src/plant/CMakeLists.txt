# The built-in plants are compiled in, so `--plant aerobat` works from any directory.
set(primer_plant_aerobat_file "${PROJECT_SOURCE_DIR}/studies/plants/aerobat.yaml")
set(primer_plant_aerobat_cad_file "${PROJECT_SOURCE_DIR}/studies/plants/aerobat_cad.yaml")
file(READ "${primer_plant_aerobat_file}" PRIMER_PLANT_AEROBAT_YAML)
file(READ "${primer_plant_aerobat_cad_file}" PRIMER_PLANT_AEROBAT_CAD_YAML)
set_property(DIRECTORY APPEND PROPERTY CMAKE_CONFIGURE_DEPENDS "${primer_plant_aerobat_file}"
             "${primer_plant_aerobat_cad_file}")
configure_file(builtin_plants.cc.in "${CMAKE_CURRENT_BINARY_DIR}/builtin_plants.cc" @ONLY)

primer_add_library(plant
  SOURCES
    plant_model.cc
    plant_io.cc
    simulate.cc
    "${CMAKE_CURRENT_BINARY_DIR}/builtin_plants.cc"
  PUBLIC_DEPS primer::common primer::linkage primer::aero Eigen3::Eigen)
