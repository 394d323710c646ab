primer_add_benchmark(sensitivity_benchmark SOURCES sensitivity_benchmark.cc
                     DEPS primer::sensitivity)
