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

# The same kernels for AVX2 and AVX-512 (aero/aero_code.h): one object library per variant,
# each object checked for symbols the linker could merge with the baseline's.
if(PRIMER_AERO_VARIANTS)
  foreach(variant Avx2 Avx512)
    string(TOLOWER ${variant} lower)
    set(isa_flags -mavx2)
    if(variant STREQUAL "Avx512")
      # Eigen refuses -mavx512f without -mfma (its bug 1638); -ffp-contract=off keeps GCC
      # from fusing, and CheckVariantObject.cmake fails the build on any FMA instruction.
      set(isa_flags -mavx512f -mfma)
    endif()
    add_library(primer_aero_kernels_${lower} OBJECT aero_kernels_variant.cc)
    primer_configure_target(primer_aero_kernels_${lower})
    target_include_directories(primer_aero_kernels_${lower} PRIVATE "${PROJECT_SOURCE_DIR}/src")
    target_link_libraries(primer_aero_kernels_${lower} PRIVATE Eigen3::Eigen)
    target_compile_definitions(primer_aero_kernels_${lower} PRIVATE PRIMER_AERO_VARIANT=${variant})
    target_compile_options(primer_aero_kernels_${lower} PRIVATE ${isa_flags} -ffp-contract=off
                           -fno-math-errno)
    primer_add_variant_object(primer_aero primer_aero_kernels_${lower} ${variant})
    string(TOUPPER ${variant} upper)
    target_compile_definitions(primer_aero PRIVATE PRIMER_HAVE_AERO_${upper})
  endforeach()
endif()
