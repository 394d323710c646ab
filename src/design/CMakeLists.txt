primer_add_library(design
  SOURCES
    design.cc
    validation.cc
  PUBLIC_DEPS primer::common primer::linkage primer::plant primer::sensitivity primer::control
    Eigen3::Eigen
  PRIVATE_DEPS NLopt::nlopt)
