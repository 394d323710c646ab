primer_add_test(aero_test
  SOURCES
    planform_test.cc
    quasi_steady_test.cc
    unsteady_lift_test.cc
    aero_model_test.cc
    generalized_force_test.cc
    allocation_counter.cc
  DEPS primer::aero Ceres::ceres)
# Count every malloc/realloc of the test code and Eigen (allocation_counter.h says why).
target_link_options(aero_test PRIVATE "LINKER:--wrap=malloc" "LINKER:--wrap=realloc")
