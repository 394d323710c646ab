primer_add_test(active_set_qp_test SOURCES active_set_qp_test.cc DEPS primer::control)
primer_add_test(hermite_simpson_test SOURCES hermite_simpson_test.cc DEPS primer::control)
primer_add_test(interior_point_qp_test SOURCES interior_point_qp_test.cc DEPS primer::control)
primer_add_test(sqp_solver_test SOURCES sqp_solver_test.cc DEPS primer::control)
primer_add_test(solver_agreement_test SOURCES solver_agreement_test.cc DEPS primer::control)
primer_add_test(plant_predictor_test SOURCES plant_predictor_test.cc DEPS primer::control)
# ~9 s in Release (the Ceres reference, a 0.35 s closed loop): out of the ASan run.
primer_add_test(mpc_controller_test SOURCES mpc_controller_test.cc DEPS primer::control LABELS slow)
primer_add_test(roll_rate_pd_test SOURCES roll_rate_pd_test.cc DEPS primer::control)
