primer_add_test(sensitivity_test SOURCES sensitivity_test.cc DEPS primer::sensitivity)
