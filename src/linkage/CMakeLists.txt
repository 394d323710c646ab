# The built-in mechanisms are compiled in, so `--mechanism aerobat` works from any directory.
primer_embed_builtins("${CMAKE_CURRENT_BINARY_DIR}/builtin_mechanisms.cc"
                      primer::linkage::internal BuiltinMechanisms
                      aerobat studies/mechanisms/aerobat.yaml)

primer_add_library(linkage
  SOURCES
    expression.cc
    mechanism.cc
    mechanism_io.cc
    linkage.cc
    gait.cc
    "${CMAKE_CURRENT_BINARY_DIR}/builtin_mechanisms.cc"
  PUBLIC_DEPS primer::common Eigen3::Eigen)
