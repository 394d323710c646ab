primer_add_test(report_file_output_test SOURCES file_output_test.cc DEPS primer::report)
