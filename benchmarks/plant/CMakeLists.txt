primer_add_benchmark(plant_benchmark SOURCES plant_benchmark.cc DEPS primer::plant Ceres::ceres)
primer_add_benchmark(trim_benchmark SOURCES trim_benchmark.cc DEPS primer::plant)
