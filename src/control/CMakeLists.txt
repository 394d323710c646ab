primer_add_library(control
  SOURCES hermite_simpson.cc
  PUBLIC_DEPS primer::common Eigen3::Eigen)
