primer_add_benchmark(plant_benchmark SOURCES plant_benchmark.cc DEPS primer::plant Ceres::ceres)
# The same five rigid parts stepped by MuJoCo in the same binary (BM_MujocoOneSecond), where
# libmujoco-dev is found (cmake/PrimerMujoco.cmake).
if(PRIMER_HAVE_MUJOCO)
  target_link_libraries(plant_benchmark PRIVATE primer::mujoco_aerobat)
  target_compile_definitions(plant_benchmark PRIVATE PRIMER_HAVE_MUJOCO=1)
endif()
primer_add_benchmark(trim_benchmark SOURCES trim_benchmark.cc DEPS primer::plant)
