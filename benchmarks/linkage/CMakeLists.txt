primer_add_benchmark(linkage_benchmark SOURCES linkage_benchmark.cc DEPS primer::linkage)
