primer_add_test(plant_test
  SOURCES
    plant_io_test.cc
    plant_dynamics_test.cc
    flight_condition_test.cc
    simulate_test.cc
  DEPS primer::plant Ceres::ceres primer::test_allocation_counter)

# MuJoCo cross-check (issue 3, "an independent engine"): built always; without MuJoCo the test
# reports itself skipped (GTEST_SKIP), so it never silently disappears. Debian's libmujoco-dev
# ships a CMake config, but its mujoco::mujoco target lists /usr/include/libqhull_r/ (present
# only with libqhull-dev) and find_dependency(OpenGL), so it fails to configure on a plain CI
# image; the header and library are found directly instead.
find_path(PRIMER_MUJOCO_INCLUDE_DIR mujoco/mujoco.h)
find_library(PRIMER_MUJOCO_LIBRARY NAMES mujoco)
if(PRIMER_MUJOCO_INCLUDE_DIR AND PRIMER_MUJOCO_LIBRARY)
  set(PRIMER_HAVE_MUJOCO ON)
  set(primer_mujoco_deps mujoco::mujoco)
  if(NOT TARGET mujoco::mujoco)
    add_library(mujoco::mujoco UNKNOWN IMPORTED)
    set_target_properties(mujoco::mujoco PROPERTIES
      IMPORTED_LOCATION "${PRIMER_MUJOCO_LIBRARY}"
      INTERFACE_INCLUDE_DIRECTORIES "${PRIMER_MUJOCO_INCLUDE_DIR}")
  endif()
else()
  set(PRIMER_HAVE_MUJOCO OFF)
  set(primer_mujoco_deps "")
endif()
add_feature_info(mujoco_crosscheck PRIMER_HAVE_MUJOCO
                 "plant cross-check against MuJoCo (libmujoco-dev; skipped without it)")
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
