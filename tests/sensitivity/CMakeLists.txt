primer_add_test(sensitivity_test SOURCES sensitivity_test.cc DEPS primer::sensitivity)
primer_add_test(sensitivity_actuator_test SOURCES actuator_test.cc DEPS primer::sensitivity)
