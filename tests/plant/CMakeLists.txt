primer_add_test(plant_test
  SOURCES
    plant_io_test.cc
    plant_dynamics_test.cc
    simulate_test.cc
  DEPS primer::plant Ceres::ceres primer::test_allocation_counter)
