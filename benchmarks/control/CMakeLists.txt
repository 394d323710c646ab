primer_add_benchmark(control_benchmark SOURCES mpc_benchmark.cc DEPS primer::control primer::plant)
