primer_add_library(report
  SOURCES gait_output.cc plot.cc html_report.cc simulation_report.cc
    sensitivity_report.cc trim_report.cc study_report.cc
  PUBLIC_DEPS primer::linkage primer::plant primer::control primer::sensitivity primer::study
    nlohmann_json::nlohmann_json)
