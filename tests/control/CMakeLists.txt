primer_add_test(hermite_simpson_test SOURCES hermite_simpson_test.cc DEPS primer::control)
