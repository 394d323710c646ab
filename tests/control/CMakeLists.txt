primer_add_test(hermite_simpson_test SOURCES hermite_simpson_test.cc DEPS primer::control)
primer_add_test(interior_point_qp_test SOURCES interior_point_qp_test.cc DEPS primer::control)
primer_add_test(sqp_solver_test SOURCES sqp_solver_test.cc DEPS primer::control)
primer_add_test(solver_agreement_test SOURCES solver_agreement_test.cc DEPS primer::control)
