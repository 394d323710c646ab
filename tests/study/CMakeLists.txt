primer_add_test(study_results_store_test SOURCES results_store_test.cc DEPS primer::study)
primer_add_test(study_runner_test SOURCES runner_test.cc DEPS primer::study)
primer_add_test(study_study_file_test SOURCES study_file_test.cc DEPS primer::study)
primer_add_test(study_runner_nlopt_test SOURCES runner_nlopt_test.cc DEPS primer::study)
