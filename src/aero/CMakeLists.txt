primer_add_library(aero
  SOURCES
    planform.cc
    quasi_steady.cc
    unsteady_lift.cc
    aero_model.cc
    aero_code.cc
  PUBLIC_DEPS primer::common Eigen3::Eigen)
# The kernels' std::sqrt as the vector instruction (aero/aero_kernels_impl.h); no other change
# (a positive argument never sets errno).
set_source_files_properties(aero_code.cc PROPERTIES COMPILE_OPTIONS -fno-math-errno)

# The same kernels for AVX2 and AVX-512 (aero/aero_code.h; cmake/PrimerHelpers.cmake).
if(PRIMER_AERO_VARIANTS)
  primer_add_isa_variants(primer_aero kernels SOURCE aero_kernels_variant.cc
    DEFINE PRIMER_AERO_VARIANT HAVE PRIMER_HAVE_AERO
    DEPS Eigen3::Eigen
    OPTIONS -fno-math-errno)
endif()
