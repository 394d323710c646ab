primer_add_test(aero_test
  SOURCES
    planform_test.cc
    quasi_steady_test.cc
    unsteady_lift_test.cc
    aero_model_test.cc
    generalized_force_test.cc
    strip_math_test.cc
    aero_code_test.cc
  DEPS primer::aero Ceres::ceres primer::test_allocation_counter)

