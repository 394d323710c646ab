primer_add_test(linkage_expression_test SOURCES expression_test.cc DEPS primer::linkage)
primer_add_test(linkage_mechanism_io_test SOURCES mechanism_io_test.cc DEPS primer::linkage)
primer_add_test(linkage_linkage_test SOURCES linkage_test.cc
                DEPS primer::linkage primer::test_allocation_counter)
primer_add_test(linkage_gait_test SOURCES gait_test.cc DEPS primer::linkage)
primer_add_test(linkage_gait_reference_test SOURCES gait_reference_test.cc DEPS primer::linkage)
