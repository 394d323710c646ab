primer_add_benchmark(plant_benchmark SOURCES plant_benchmark.cc DEPS primer::plant Ceres::ceres)
