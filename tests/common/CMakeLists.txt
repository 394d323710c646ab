primer_add_test(common_test
  SOURCES error_test.cc rng_test.cc termination_test.cc derivative_check_test.cc
  DEPS primer::common)
primer_add_test(common_yaml_reader_test SOURCES yaml_reader_test.cc DEPS primer::common)
primer_add_test(common_output_test SOURCES output_test.cc DEPS primer::common)
primer_add_test(common_assignment_test SOURCES assignment_test.cc DEPS primer::common)
primer_add_test(common_fields_test SOURCES fields_test.cc DEPS primer::common)
