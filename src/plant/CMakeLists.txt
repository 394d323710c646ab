# The built-in plants are compiled in, so `--plant aerobat` works from any directory.
primer_embed_builtins("${CMAKE_CURRENT_BINARY_DIR}/builtin_plants.cc"
                      primer::plant::internal BuiltinPlants
                      aerobat studies/plants/aerobat.yaml
                      aerobat_cad studies/plants/aerobat_cad.yaml
                      aerobat_group studies/plants/aerobat_group.yaml)

primer_add_library(plant
  SOURCES
    plant_model.cc
    plant_io.cc
    simulate.cc
    trim.cc
    "${CMAKE_CURRENT_BINARY_DIR}/builtin_plants.cc"
  PUBLIC_DEPS primer::common primer::linkage primer::aero Eigen3::Eigen
  PRIVATE_DEPS Ceres::ceres)
