primer_add_benchmark(aero_benchmark SOURCES aero_benchmark.cc DEPS primer::aero Ceres::ceres)
