primer_add_benchmark(study_benchmark SOURCES study_benchmark.cc DEPS primer::study)
