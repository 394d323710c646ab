primer_add_library(sensitivity
  SOURCES sensitivity.cc
  PUBLIC_DEPS primer::common primer::linkage primer::aero primer::plant Eigen3::Eigen
  PRIVATE_DEPS Ceres::ceres)
