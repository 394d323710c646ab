primer_add_library(common
  SOURCES assignment.cc error.cc fields.cc output.cc rng.cc termination.cc yaml_reader.cc
  PUBLIC_DEPS Eigen3::Eigen yaml-cpp nlohmann_json::nlohmann_json)
