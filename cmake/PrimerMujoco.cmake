# MuJoCo, the plant's independent engine: the cross-check (tests/plant/mujoco_crosscheck_test.cc)
# and the speed peer (benchmarks/plant/mujoco_benchmark.cc) share the Aerobat's MuJoCo model
# (tests/support/mujoco_aerobat.h, library primer::mujoco_aerobat). Debian's libmujoco-dev ships
# a CMake config, but its mujoco::mujoco target lists /usr/include/libqhull_r/ (present only with
# libqhull-dev) and find_dependency(OpenGL), so it fails to configure on a plain CI image; the
# header and library are found directly instead. Include after add_subdirectory(src).
find_path(PRIMER_MUJOCO_INCLUDE_DIR mujoco/mujoco.h)
find_library(PRIMER_MUJOCO_LIBRARY NAMES mujoco)
if(PRIMER_MUJOCO_INCLUDE_DIR AND PRIMER_MUJOCO_LIBRARY)
  set(PRIMER_HAVE_MUJOCO ON)
  if(NOT TARGET mujoco::mujoco)
    add_library(mujoco::mujoco UNKNOWN IMPORTED)
    set_target_properties(mujoco::mujoco PROPERTIES
      IMPORTED_LOCATION "${PRIMER_MUJOCO_LIBRARY}"
      INTERFACE_INCLUDE_DIRECTORIES "${PRIMER_MUJOCO_INCLUDE_DIR}")
  endif()
  add_library(primer_mujoco_aerobat STATIC "${PROJECT_SOURCE_DIR}/tests/support/mujoco_aerobat.cc")
  add_library(primer::mujoco_aerobat ALIAS primer_mujoco_aerobat)
  target_include_directories(primer_mujoco_aerobat PUBLIC "${PROJECT_SOURCE_DIR}/tests")
  target_link_libraries(primer_mujoco_aerobat PUBLIC primer::plant mujoco::mujoco)
  primer_configure_target(primer_mujoco_aerobat)
else()
  set(PRIMER_HAVE_MUJOCO OFF)
endif()
add_feature_info(mujoco PRIMER_HAVE_MUJOCO
                 "plant cross-check and speed peer MuJoCo (libmujoco-dev; the test skips without it)")
