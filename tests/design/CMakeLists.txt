primer_add_test(design_test SOURCES design_test.cc DEPS primer::design)
primer_add_test(design_optimizer_test SOURCES optimizer_test.cc DEPS primer::design NLopt::nlopt)
primer_add_test(design_validation_test SOURCES validation_test.cc DEPS primer::design)
