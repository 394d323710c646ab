# The built-in actuator classes are compiled in, so `--actuator micro_servo` works anywhere.
primer_embed_builtins("${CMAKE_CURRENT_BINARY_DIR}/builtin_actuators.cc"
                      primer::sensitivity::internal BuiltinActuators
                      micro_servo studies/actuators/micro_servo.yaml
                      voice_coil studies/actuators/voice_coil.yaml)

primer_add_library(sensitivity
  SOURCES
    actuator.cc
    sensitivity.cc
    "${CMAKE_CURRENT_BINARY_DIR}/builtin_actuators.cc"
  PUBLIC_DEPS primer::common primer::linkage primer::aero primer::plant Eigen3::Eigen
  PRIVATE_DEPS Ceres::ceres)
