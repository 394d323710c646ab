primer_add_test(plant_test
  SOURCES
    plant_io_test.cc
    plant_dynamics_test.cc
    flight_condition_test.cc
    simulate_test.cc
  DEPS primer::plant Ceres::ceres primer::test_allocation_counter)

# MuJoCo cross-check (issue 3, "an independent engine"): built always; without MuJoCo the test
# reports itself skipped (GTEST_SKIP), so it never silently disappears (cmake/PrimerMujoco.cmake).
set(primer_mujoco_deps "")
if(PRIMER_HAVE_MUJOCO)
  set(primer_mujoco_deps primer::mujoco_aerobat)
endif()
primer_add_test(plant_mujoco_crosscheck_test
  SOURCES mujoco_crosscheck_test.cc
  DEPS primer::plant ${primer_mujoco_deps})
target_compile_definitions(plant_mujoco_crosscheck_test PRIVATE
  PRIMER_HAVE_MUJOCO=$<BOOL:${PRIMER_HAVE_MUJOCO}>)

# Trim: the shooting and Floquet machinery on closed-form cases (fast), and the Aerobat's own
# orbit (label "slow": ~10 s in Release; the ASan stage leaves it out).
primer_add_test(plant_trim_test SOURCES trim_test.cc DEPS primer::plant)
primer_add_test(plant_trim_aerobat_test SOURCES trim_aerobat_test.cc DEPS primer::plant
                LABELS slow)
