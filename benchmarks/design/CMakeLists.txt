primer_add_benchmark(design_benchmark SOURCES design_benchmark.cc DEPS primer::design)
