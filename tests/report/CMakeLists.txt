primer_add_test(report_file_output_test SOURCES file_output_test.cc DEPS primer::report)
primer_add_test(report_plot_test SOURCES plot_test.cc DEPS primer::report)
primer_add_test(report_html_report_test SOURCES html_report_test.cc DEPS primer::report)
primer_add_test(report_sensitivity_report_test SOURCES sensitivity_report_test.cc DEPS primer::report)
