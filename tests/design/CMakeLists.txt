primer_add_test(design_test SOURCES design_test.cc DEPS primer::design)
primer_add_test(design_optimizer_test SOURCES optimizer_test.cc DEPS primer::design NLopt::nlopt)
primer_add_test(design_validation_test SOURCES validation_test.cc DEPS primer::design)
# Free flight from the trimmed orbit: the trim alone is ~3 s of CPU in Release.
primer_add_test(design_validation_trim_test SOURCES validation_trim_test.cc DEPS primer::design
                LABELS slow)
