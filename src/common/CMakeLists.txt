primer_add_library(common
  SOURCES assignment.cc error.cc output.cc rng.cc termination.cc yaml_reader.cc
  PUBLIC_DEPS Eigen3::Eigen yaml-cpp)
