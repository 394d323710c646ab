primer_add_library(aero
  SOURCES
    planform.cc
    quasi_steady.cc
    unsteady_lift.cc
    aero_model.cc
  PUBLIC_DEPS primer::common Eigen3::Eigen)
